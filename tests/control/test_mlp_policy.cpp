// MlpPolicy: golden match against a naive implementation, load-time validation messages, output
// limits under extreme weights and inputs, and an allocation-free forward pass.
//
// Allocation check: the forward pass touches only Eigen storage (its std::vector of buffers is
// sized in the constructor), and Eigen allocates with malloc, so Eigen's own runtime check
// (EIGEN_RUNTIME_NO_MALLOC, an eigen_assert) is switched on for this file, asserts included.
#undef NDEBUG
#define EIGEN_RUNTIME_NO_MALLOC
#include <Eigen/Core>
#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "racetick/control/policy/mlp_policy.hpp"
#include "support/catch.hpp"
#include "support/test_files.hpp"

using namespace racetick;
using nlohmann::json;

namespace {

json random_weights_json(std::mt19937& rng, int obs_size, const std::vector<int>& hidden,
                         const std::vector<std::string>& acts, double scale = 0.5) {
  std::normal_distribution<double> n(0.0, scale);
  std::uniform_real_distribution<double> u(0.1, 3.0);
  json j;
  j["format"] = "racetick.mlp_policy";
  j["version"] = 1;
  j["observation"] = {{"layout", "racetick.obs.v1"}, {"size", obs_size}};
  json mean = json::array(), var = json::array();
  for (int i = 0; i < obs_size; ++i) {
    mean.push_back(n(rng));
    var.push_back(u(rng));
  }
  j["normalization"] = {{"mean", mean}, {"var", var}, {"clip", 5.0}, {"epsilon", 1e-8}};
  std::vector<int> sizes{obs_size};
  sizes.insert(sizes.end(), hidden.begin(), hidden.end());
  sizes.push_back(4);
  json layers = json::array();
  for (std::size_t l = 0; l + 1 < sizes.size(); ++l) {
    json w = json::array();
    for (int r = 0; r < sizes[l + 1]; ++r) {
      json row = json::array();
      for (int c = 0; c < sizes[l]; ++c) row.push_back(n(rng));
      w.push_back(row);
    }
    json b = json::array();
    for (int r = 0; r < sizes[l + 1]; ++r) b.push_back(n(rng));
    layers.push_back({{"in", sizes[l]},
                      {"out", sizes[l + 1]},
                      {"activation", acts[l % acts.size()]},
                      {"weight", w},
                      {"bias", b}});
  }
  j["layers"] = layers;
  j["action"] = {
      {"mode", "rate"}, {"squash", "tanh"}, {"low", {0.1, -0.8, -0.9, -0.5}}, {"high", {0.9, 0.8, 0.7, 0.5}}};
  return j;
}

// Independent reference: plain loops over std::vector, reading the JSON directly.
std::vector<double> naive_forward(const json& j, const std::vector<double>& obs) {
  const auto& nrm = j["normalization"];
  const double clip = nrm["clip"].get<double>();
  const double eps = nrm["epsilon"].get<double>();
  std::vector<double> x(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) {
    double z = (obs[i] - nrm["mean"][i].get<double>()) / std::sqrt(nrm["var"][i].get<double>() + eps);
    if (z > clip) z = clip;
    if (z < -clip) z = -clip;
    x[i] = z;
  }
  for (const auto& layer : j["layers"]) {
    const auto& w = layer["weight"];
    std::vector<double> y(w.size());
    for (std::size_t r = 0; r < w.size(); ++r) {
      double s = layer["bias"][r].get<double>();
      for (std::size_t c = 0; c < x.size(); ++c) s += w[r][c].get<double>() * x[c];
      const std::string a = layer["activation"];
      if (a == "tanh") s = std::tanh(s);
      if (a == "relu") s = s > 0.0 ? s : 0.0;
      if (a == "elu") s = s > 0.0 ? s : std::exp(s) - 1.0;
      y[r] = s;
    }
    x = y;
  }
  std::vector<double> out(4);
  for (std::size_t i = 0; i < 4; ++i) {
    const double lo = j["action"]["low"][i].get<double>();
    const double hi = j["action"]["high"][i].get<double>();
    out[i] = lo + (std::tanh(x[i]) + 1.0) / 2.0 * (hi - lo);
  }
  return out;
}

std::string load_error(const std::string& name, const json& j) {
  const std::string path = test::write_test_file(name, j.dump());
  try {
    (void)MlpPolicy::from_json(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "<no error>";
}

}  // namespace

TEST_CASE("mlp_policy: forward pass matches a naive implementation within 1e-5") {
  std::mt19937 rng(1234);
  const std::vector<std::vector<int>> shapes{{64, 64}, {32}, {16, 24, 8}, {}};
  const std::vector<std::vector<std::string>> acts{
      {"tanh"}, {"relu", "identity"}, {"elu", "tanh", "relu"}, {"identity"}};
  for (std::size_t s = 0; s < shapes.size(); ++s) {
    const json j = random_weights_json(rng, 42, shapes[s], acts[s]);
    MlpPolicy policy =
        MlpPolicy::from_json(test::write_test_file("golden_" + std::to_string(s) + ".json", j.dump()));
    std::normal_distribution<double> n(0.0, 2.0);
    for (int trial = 0; trial < 50; ++trial) {
      std::vector<double> obs(42);
      for (double& v : obs) v = n(rng);
      std::array<double, 4> a{};
      REQUIRE(policy.forward(obs, a));
      const std::vector<double> ref = naive_forward(j, obs);
      for (std::size_t i = 0; i < 4; ++i) CHECK(std::abs(a[i] - ref[i]) < 1e-5);
    }
  }
}

TEST_CASE("mlp_policy: the same input gives the same action (deterministic mean action)") {
  std::mt19937 rng(7);
  json j = random_weights_json(rng, 42, {32}, {"tanh"});
  j["action"]["log_std"] = {-0.5, -0.5, -0.5, -0.5};  // a PPO export's exploration noise: ignored
  MlpPolicy policy(MlpWeights::from_json(j, "mem"));
  std::vector<double> obs(42, 0.3);
  std::array<double, 4> a{}, b{};
  REQUIRE(policy.forward(obs, a));
  REQUIRE(policy.forward(obs, b));
  CHECK(a == b);
}

TEST_CASE("mlp_policy: forward() does not allocate") {
  std::mt19937 rng(3);
  MlpPolicy policy(MlpWeights::from_json(random_weights_json(rng, 42, {64, 64}, {"tanh", "elu"}), "mem"));
  std::vector<double> obs(42, 0.1);
  std::array<double, 4> a{};
  policy.forward(obs, a);                         // warm-up
  Eigen::internal::set_is_malloc_allowed(false);  // an Eigen heap allocation now aborts the test
  for (int i = 0; i < 100; ++i) {
    obs[static_cast<std::size_t>(i % 42)] += 0.01;
    policy.forward(obs, a);
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(std::isfinite(a[0]));
}

TEST_CASE("mlp_policy: output never leaves the action limits under extreme weights and inputs") {
  std::mt19937 rng(99);
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  for (int k = 0; k < 20; ++k) {
    const json j = random_weights_json(rng, 42, {16}, {k % 2 ? "relu" : "identity"}, 1e6);  // huge weights
    MlpPolicy policy(MlpWeights::from_json(j, "mem"));
    std::uniform_real_distribution<double> pick(0.0, 1.0);
    for (int trial = 0; trial < 100; ++trial) {
      std::vector<double> obs(42);
      for (double& v : obs) {
        const double r = pick(rng);
        v = r < 0.1 ? inf : r < 0.2 ? -inf : r < 0.3 ? nan : r < 0.4 ? 1e300 : (r - 0.7) * 1e6;
      }
      std::array<double, 4> a{-7.0, -7.0, -7.0, -7.0};
      if (policy.forward(obs, a)) {
        const auto& w = policy.weights();
        for (std::size_t i = 0; i < 4; ++i) {
          CHECK(std::isfinite(a[i]));
          CHECK(a[i] >= w.action_low[i]);
          CHECK(a[i] <= w.action_high[i]);
        }
      } else {
        CHECK(a[0] == -7.0);  // untouched: the caller falls back
      }
    }
  }
}

TEST_CASE("mlp_policy: a wrong-size observation is refused, not read out of bounds") {
  std::mt19937 rng(5);
  MlpPolicy policy(MlpWeights::from_json(random_weights_json(rng, 42, {8}, {"tanh"}), "mem"));
  std::vector<double> obs(41, 0.0);
  std::array<double, 4> a{};
  CHECK_FALSE(policy.forward(obs, a));
}

TEST_CASE("mlp_policy: malformed weights files are rejected with the field named") {
  std::mt19937 rng(11);
  const json good = random_weights_json(rng, 42, {8}, {"tanh"});
  auto with = [&](auto edit) {
    json j = good;
    edit(j);
    return j;
  };
  RACETICK_CHECK_CONTAINS(load_error("m1.json", with([](json& j) { j.erase("layers"); })),
                          "m1.json: field 'layers': expected a value (missing key)");
  RACETICK_CHECK_CONTAINS(load_error("m2.json", with([](json& j) { j["version"] = 2; })),
                          "m2.json: field 'version': expected 1 (this runtime's format), got 2");
  RACETICK_CHECK_CONTAINS(load_error("m3.json", with([](json& j) { j["format"] = "onnx"; })),
                          "m3.json: field 'format': expected \"racetick.mlp_policy\"");
  RACETICK_CHECK_CONTAINS(
      load_error("m4.json", with([](json& j) { j["layers"][0]["weight"][3].erase(0); })),
      "m4.json: field 'layers[0].weight[3]': expected an array of 42 numbers, got an array of 41");
  RACETICK_CHECK_CONTAINS(load_error("m5.json", with([](json& j) { j["layers"][1]["in"] = 9; })),
                          "m5.json: field 'layers[1].in': expected 8 (the previous layer's out), got 9");
  RACETICK_CHECK_CONTAINS(
      load_error("m6.json", with([](json& j) { j["layers"][0]["weight"][0][5] = "NaN"; })),
      "m6.json: field 'layers[0].weight[0][5]': expected a number");
  // nlohmann writes NaN as null: a NaN weight arrives as null.
  RACETICK_CHECK_CONTAINS(
      load_error("m7.json", with([](json& j) { j["layers"][0]["bias"][2] = std::nan(""); })),
      "m7.json: field 'layers[0].bias[2]': expected a number, got null");
  RACETICK_CHECK_CONTAINS(
      load_error("m8.json", with([](json& j) { j["observation"]["size"] = 40; })),
      "m8.json: field 'normalization.mean': expected an array of 40 numbers, got an array of 42");
  RACETICK_CHECK_CONTAINS(
      load_error("m9.json", with([](json& j) { j["layers"][0]["activation"] = "gelu"; })),
      "m9.json: field 'layers[0].activation': expected one of \"tanh\", \"relu\", \"elu\", \"identity\"");
  RACETICK_CHECK_CONTAINS(load_error("m10.json", with([](json& j) { j["action"]["mode"] = "angle"; })),
                          "m10.json: field 'action.mode': expected \"rate\"");
  RACETICK_CHECK_CONTAINS(load_error("m11.json", with([](json& j) { j["action"]["high"][2] = 1.5; })),
                          "m11.json: field 'action.high[2]'");
  RACETICK_CHECK_CONTAINS(load_error("m12.json", with([](json& j) { j["normalization"]["var"][4] = -1.0; })),
                          "m12.json: field 'normalization.var[4]': expected a variance >= 0");
  RACETICK_CHECK_CONTAINS(load_error("m13.json", with([](json& j) { j["layers"][1]["out"] = 3; })),
                          "m13.json: field 'layers[1].weight': expected 3 rows");
  RACETICK_CHECK_CONTAINS(load_error("m14.json", with([](json& j) { j["extra"] = 1; })),
                          "m14.json: field 'extra': expected no such field");
  RACETICK_CHECK_CONTAINS(load_error("m15.json", with([](json& j) { j["action"]["low"][0] = -0.5; })),
                          "m15.json: field 'action.low[0]': expected a value in [0, 1]");
  RACETICK_CHECK_CONTAINS(
      load_error("m16.json", with([](json& j) { j["observation"]["gate_source"] = "lidar"; })),
      "m16.json: field 'observation.gate_source': expected \"fused\" or \"map\", got string \"lidar\"");
  CHECK(load_error("ok.json", good) == "<no error>");
  CHECK(MlpWeights::from_json(good, "mem").observation_gate_source == "fused");  // absent: fused
}

TEST_CASE("mlp_policy: to_json round-trips exactly") {
  std::mt19937 rng(21);
  const MlpWeights w = MlpWeights::from_json(random_weights_json(rng, 42, {8, 8}, {"elu"}), "mem");
  const MlpWeights back = MlpWeights::from_json(w.to_json(), "mem");
  REQUIRE(back.layers.size() == w.layers.size());
  for (std::size_t i = 0; i < w.layers.size(); ++i) {
    CHECK(back.layers[i].weight == w.layers[i].weight);
    CHECK(back.layers[i].bias == w.layers[i].bias);
    CHECK(back.layers[i].activation == w.layers[i].activation);
  }
  CHECK(back.obs_mean == w.obs_mean);
  CHECK(back.action_high == w.action_high);
  CHECK(back.observation_gate_source == "fused");
  CHECK_FALSE(w.to_json()["observation"].contains("gate_source"));  // files of the fused kind unchanged
  MlpWeights m = w;
  m.observation_gate_source = "map";
  CHECK(MlpWeights::from_json(m.to_json(), "mem").observation_gate_source == "map");
}
