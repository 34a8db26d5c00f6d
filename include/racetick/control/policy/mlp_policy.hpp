// MlpPolicy: a multilayer perceptron loaded from a versioned JSON weights file
// ("racetick.mlp_policy" v1) and evaluated with a deterministic, allocation-free Eigen forward pass:
// normalise (mean/var/clip) -> dense layers (tanh/relu/elu/identity) -> tanh squash -> [low, high]
// per action. The file is validated on load; every error names the file and the field.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "racetick/core/command.hpp"
#include "racetick/io/json_fields.hpp"

namespace racetick {

enum class Activation : std::uint8_t { identity = 0, tanh, relu, elu };

inline const char* to_string(Activation a) noexcept {
  switch (a) {
    case Activation::tanh: return "tanh";
    case Activation::relu: return "relu";
    case Activation::elu: return "elu";
    case Activation::identity: break;
  }
  return "identity";
}

/// The weights file in memory (what a trainer writes; what MlpPolicy validates and runs).
struct MlpWeights {
  static constexpr const char* format_name = "racetick.mlp_policy";
  static constexpr int format_version = 1;
  static constexpr int max_layers = 8;
  static constexpr int max_width = 1024;
  static constexpr int action_size = 4;  ///< throttle, roll, pitch, yaw (rate mode: CTBR)

  struct Layer {
    Eigen::MatrixXd weight;  ///< out x in
    Eigen::VectorXd bias;    ///< out
    Activation activation = Activation::tanh;
  };

  std::string observation_layout = "racetick.obs.v1";
  int observation_size = 0;
  /// Where the observation's gate blocks (gate_position, gate_axis, gate_valid, velocity) come from:
  /// "fused" (the fused estimate, perception) or "map" (the map's target gate seen from the drone
  /// state estimate; the corner blocks are then zero: PolicyController, docs/training.md).
  std::string observation_gate_source = "fused";
  Eigen::VectorXd obs_mean;
  Eigen::VectorXd obs_var;
  double obs_clip = 10.0;
  double obs_epsilon = 1e-8;
  std::vector<Layer> layers;
  CommandMode action_mode = CommandMode::rate;
  std::array<double, action_size> action_low{0.0, -1.0, -1.0, -1.0};
  std::array<double, action_size> action_high{1.0, 1.0, 1.0, 1.0};
  nlohmann::json meta = nlohmann::json::object();  ///< how the weights were made; `training` names the method

  /// meta.training: "distilled" (imitation of another controller) or "ppo" (reinforcement learning);
  /// "unspecified" when the file does not say.
  [[nodiscard]] std::string training() const { return meta.value("training", std::string("unspecified")); }

  /// Reads and validates a file.
  static MlpWeights from_json(const std::string& path) {
    return from_json(json_fields::load_file(path), path);
  }

  static MlpWeights from_json(const nlohmann::json& j, const std::string& file) {
    namespace jf = json_fields;
    MlpWeights w;
    jf::object(j, file, "");
    jf::only_keys(j, file, "",
                  {"format", "version", "observation", "normalization", "layers", "action", "meta"});
    if (jf::string(jf::member(j, file, "", "format"), file, "format") != format_name) {
      jf::fail(file, "format", std::string("\"") + format_name + "\"", jf::describe(j["format"]));
    }
    const int version = jf::integer(jf::member(j, file, "", "version"), file, "version", 0, 1 << 20);
    if (version != format_version) {
      jf::fail(file, "version", std::to_string(format_version) + " (this runtime's format)",
               std::to_string(version));
    }

    const auto& o = jf::object(jf::member(j, file, "", "observation"), file, "observation");
    jf::only_keys(o, file, "observation", {"layout", "size", "gate_source"});
    w.observation_layout =
        jf::string(jf::member(o, file, "observation", "layout"), file, "observation.layout");
    if (o.contains("gate_source")) {
      w.observation_gate_source = jf::string(o["gate_source"], file, "observation.gate_source");
      if (w.observation_gate_source != "fused" && w.observation_gate_source != "map")
        jf::fail(file, "observation.gate_source", "\"fused\" or \"map\"", jf::describe(o["gate_source"]));
    }
    w.observation_size =
        jf::integer(jf::member(o, file, "observation", "size"), file, "observation.size", 1, max_width);

    const auto& n = jf::object(jf::member(j, file, "", "normalization"), file, "normalization");
    jf::only_keys(n, file, "normalization", {"mean", "var", "clip", "epsilon"});
    w.obs_mean =
        vector(jf::member(n, file, "normalization", "mean"), file, "normalization.mean", w.observation_size);
    w.obs_var =
        vector(jf::member(n, file, "normalization", "var"), file, "normalization.var", w.observation_size);
    for (Eigen::Index i = 0; i < w.obs_var.size(); ++i) {
      if (w.obs_var[i] < 0.0) {
        jf::fail(file, "normalization.var[" + std::to_string(i) + "]", "a variance >= 0",
                 std::to_string(w.obs_var[i]));
      }
    }
    w.obs_clip =
        jf::number(jf::member(n, file, "normalization", "clip"), file, "normalization.clip", 1e-6, 1e6);
    if (n.contains("epsilon"))
      w.obs_epsilon = jf::number(n["epsilon"], file, "normalization.epsilon", 0.0, 1.0);

    const auto& layers = jf::member(j, file, "", "layers");
    if (!layers.is_array() || layers.empty() || layers.size() > static_cast<std::size_t>(max_layers)) {
      jf::fail(file, "layers", "an array of 1.." + std::to_string(max_layers) + " layers",
               jf::describe(layers));
    }
    int in_size = w.observation_size;
    for (std::size_t li = 0; li < layers.size(); ++li) {
      const std::string p = "layers[" + std::to_string(li) + "]";
      const auto& l = jf::object(layers[li], file, p);
      jf::only_keys(l, file, p, {"in", "out", "activation", "weight", "bias"});
      const int lin = jf::integer(jf::member(l, file, p, "in"), file, p + ".in", 1, max_width);
      const int lout = jf::integer(jf::member(l, file, p, "out"), file, p + ".out", 1, max_width);
      if (lin != in_size) {
        jf::fail(file, p + ".in",
                 std::to_string(in_size) + (li == 0 ? " (observation.size)" : " (the previous layer's out)"),
                 std::to_string(lin));
      }
      Layer layer;
      layer.activation = activation(jf::member(l, file, p, "activation"), file, p + ".activation");
      layer.weight = matrix(jf::member(l, file, p, "weight"), file, p + ".weight", lout, lin);
      layer.bias = vector(jf::member(l, file, p, "bias"), file, p + ".bias", lout);
      w.layers.push_back(std::move(layer));
      in_size = lout;
    }
    if (in_size != action_size) {
      jf::fail(file, "layers[" + std::to_string(layers.size() - 1) + "].out",
               std::to_string(action_size) + " (throttle, roll, pitch, yaw)", std::to_string(in_size));
    }

    const auto& a = jf::object(jf::member(j, file, "", "action"), file, "action");
    jf::only_keys(a, file, "action", {"mode", "squash", "low", "high", "log_std"});
    const std::string mode = jf::string(jf::member(a, file, "action", "mode"), file, "action.mode");
    if (mode != "rate")
      jf::fail(file, "action.mode", "\"rate\" (collective thrust + body rates)", jf::describe(a["mode"]));
    w.action_mode = CommandMode::rate;
    const std::string squash = jf::string(jf::member(a, file, "action", "squash"), file, "action.squash");
    if (squash != "tanh") jf::fail(file, "action.squash", "\"tanh\"", jf::describe(a["squash"]));
    const Eigen::VectorXd low = vector(jf::member(a, file, "action", "low"), file, "action.low", action_size);
    const Eigen::VectorXd high =
        vector(jf::member(a, file, "action", "high"), file, "action.high", action_size);
    for (int i = 0; i < action_size; ++i) {
      const double lo_lim = i == 0 ? 0.0 : -1.0;  // throttle [0, 1]; rates [-1, 1] (normalised)
      const std::string idx = "[" + std::to_string(i) + "]";
      if (low[i] < lo_lim || low[i] > 1.0) {
        jf::fail(file, "action.low" + idx, "a value in [" + std::to_string(static_cast<int>(lo_lim)) + ", 1]",
                 std::to_string(low[i]));
      }
      if (high[i] <= low[i] || high[i] > 1.0) {
        jf::fail(file, "action.high" + idx, "a value in (action.low" + idx + ", 1]", std::to_string(high[i]));
      }
      w.action_low[static_cast<std::size_t>(i)] = low[i];
      w.action_high[static_cast<std::size_t>(i)] = high[i];
    }
    if (a.contains("log_std"))
      (void)vector(a["log_std"], file, "action.log_std", action_size);  // ignored: mean action
    if (j.contains("meta")) w.meta = jf::object(j["meta"], file, "meta");
    if (w.meta.contains("training")) {
      const nlohmann::json& t = w.meta["training"];
      if (!t.is_string() || (t != "distilled" && t != "ppo"))
        jf::fail(file, "meta.training", "\"distilled\" or \"ppo\"", t.dump());
    }
    return w;
  }

  /// The same layout from_json reads (trainers use it to write files).
  [[nodiscard]] nlohmann::json to_json() const {
    using nlohmann::json;
    auto vec = [](const Eigen::VectorXd& v) {
      json a = json::array();
      for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
      return a;
    };
    json ls = json::array();
    for (const Layer& l : layers) {
      json rows = json::array();
      for (Eigen::Index r = 0; r < l.weight.rows(); ++r) rows.push_back(vec(l.weight.row(r).transpose()));
      ls.push_back(json{{"in", l.weight.cols()},
                        {"out", l.weight.rows()},
                        {"activation", to_string(l.activation)},
                        {"weight", rows},
                        {"bias", vec(l.bias)}});
    }
    json observation{{"layout", observation_layout}, {"size", observation_size}};
    if (observation_gate_source != "fused") observation["gate_source"] = observation_gate_source;
    return json{
        {"format", format_name},
        {"version", format_version},
        {"observation", observation},
        {"normalization",
         {{"mean", vec(obs_mean)}, {"var", vec(obs_var)}, {"clip", obs_clip}, {"epsilon", obs_epsilon}}},
        {"layers", ls},
        {"action", {{"mode", "rate"}, {"squash", "tanh"}, {"low", action_low}, {"high", action_high}}},
        {"meta", meta}};
  }

 private:
  static Activation activation(const nlohmann::json& j, const std::string& file, const std::string& field) {
    const std::string s = json_fields::string(j, file, field);
    if (s == "tanh") return Activation::tanh;
    if (s == "relu") return Activation::relu;
    if (s == "elu") return Activation::elu;
    if (s == "identity" || s == "linear") return Activation::identity;
    json_fields::fail(file, field, "one of \"tanh\", \"relu\", \"elu\", \"identity\"",
                      json_fields::describe(j));
  }
  static Eigen::VectorXd vector(const nlohmann::json& j, const std::string& file, const std::string& field,
                                int n) {
    if (!j.is_array() || static_cast<int>(j.size()) != n) {
      json_fields::fail(file, field, "an array of " + std::to_string(n) + " numbers",
                        j.is_array() ? "an array of " + std::to_string(j.size()) : json_fields::describe(j));
    }
    Eigen::VectorXd v(n);
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      v[i] = json_fields::number(j[u], file, field + "[" + std::to_string(i) + "]");
    }
    return v;
  }
  static Eigen::MatrixXd matrix(const nlohmann::json& j, const std::string& file, const std::string& field,
                                int rows, int cols) {
    if (!j.is_array() || static_cast<int>(j.size()) != rows) {
      json_fields::fail(file, field,
                        std::to_string(rows) + " rows (out) of " + std::to_string(cols) + " numbers (in)",
                        j.is_array() ? std::to_string(j.size()) + " rows" : json_fields::describe(j));
    }
    Eigen::MatrixXd m(rows, cols);
    for (int r = 0; r < rows; ++r) {
      const Eigen::VectorXd row =
          vector(j[static_cast<std::size_t>(r)], file, field + "[" + std::to_string(r) + "]", cols);
      m.row(r) = row.transpose();
    }
    return m;
  }
};

/// Runs an MlpWeights. Buffers are sized in the constructor; forward() never allocates.
class MlpPolicy {
 public:
  explicit MlpPolicy(MlpWeights weights) : w_(std::move(weights)) {
    inv_std_ = (w_.obs_var.array() + w_.obs_epsilon).sqrt().inverse().matrix();
    for (Eigen::Index i = 0; i < inv_std_.size(); ++i) {
      if (!std::isfinite(inv_std_[i])) inv_std_[i] = 0.0;  // var + eps == 0: a constant input, ignore it
    }
    buffers_.resize(w_.layers.size() + 1);
    buffers_[0] = Eigen::VectorXd::Zero(w_.observation_size);
    for (std::size_t i = 0; i < w_.layers.size(); ++i) {
      buffers_[i + 1] = Eigen::VectorXd::Zero(w_.layers[i].weight.rows());
    }
  }

  static MlpPolicy from_json(const std::string& path) { return MlpPolicy(MlpWeights::from_json(path)); }

  [[nodiscard]] const MlpWeights& weights() const noexcept { return w_; }
  [[nodiscard]] int observation_size() const noexcept { return w_.observation_size; }

  /// Deterministic mean action, mapped into [low, high] per axis. Returns false (and leaves
  /// `action` untouched) when the input has the wrong size or an output is not finite.
  bool forward(std::span<const double> observation,
               std::array<double, MlpWeights::action_size>& action) noexcept {
    if (static_cast<int>(observation.size()) != w_.observation_size) return false;
    Eigen::VectorXd& x = buffers_[0];
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double v = observation[static_cast<std::size_t>(i)];
      // A non-finite input is treated as the mean (0 after normalisation), not propagated.
      const double z = std::isfinite(v) ? (v - w_.obs_mean[i]) * inv_std_[i] : 0.0;
      x[i] = std::clamp(z, -w_.obs_clip, w_.obs_clip);
    }
    for (std::size_t l = 0; l < w_.layers.size(); ++l) {
      const MlpWeights::Layer& layer = w_.layers[l];
      Eigen::VectorXd& y = buffers_[l + 1];
      y.noalias() = layer.weight * buffers_[l];
      y += layer.bias;
      activate(y, layer.activation);
    }
    const Eigen::VectorXd& out = buffers_.back();
    std::array<double, MlpWeights::action_size> a{};
    for (std::size_t i = 0; i < a.size(); ++i) {
      const double u = out[static_cast<Eigen::Index>(i)];
      if (!std::isfinite(u)) return false;
      const double t = std::tanh(u);
      a[i] = w_.action_low[i] + 0.5 * (t + 1.0) * (w_.action_high[i] - w_.action_low[i]);
      a[i] = std::clamp(a[i], w_.action_low[i], w_.action_high[i]);
    }
    action = a;
    return true;
  }

 private:
  static void activate(Eigen::VectorXd& y, Activation a) noexcept {
    switch (a) {
      case Activation::tanh: y = y.array().tanh().matrix(); break;
      case Activation::relu: y = y.array().max(0.0).matrix(); break;
      case Activation::elu:
        for (Eigen::Index i = 0; i < y.size(); ++i) y[i] = y[i] > 0.0 ? y[i] : std::expm1(y[i]);
        break;
      case Activation::identity: break;
    }
  }

  MlpWeights w_;
  Eigen::VectorXd inv_std_;
  std::vector<Eigen::VectorXd> buffers_;  ///< [0] normalised input, [i+1] layer i's output
};

}  // namespace racetick
