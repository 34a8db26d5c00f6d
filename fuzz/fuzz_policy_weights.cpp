// Fuzz target: the policy weights loader (control/policy/mlp_policy.hpp, MlpWeights::from_json).
// Any input loads or throws std::runtime_error; loaded weights build a policy whose forward pass on
// zero, NaN and huge observations either fails cleanly or gives an action inside [low, high].
#include <array>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <vector>

#include "fuzz_support.hpp"
#include "racetick/control/policy/mlp_policy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const nlohmann::json j = nlohmann::json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  racetick::MlpWeights w;
  try {
    w = racetick::MlpWeights::from_json(j, "fuzz_weights.json");
  } catch (const std::runtime_error&) {
    return 0;
  }
  racetick::MlpPolicy policy(w);
  std::vector<double> obs(static_cast<std::size_t>(policy.observation_size()), 0.0);
  for (const double v : {0.0, std::numeric_limits<double>::quiet_NaN(), 1e300, -1e300}) {
    std::fill(obs.begin(), obs.end(), v);
    std::array<double, racetick::MlpWeights::action_size> action{};
    if (!policy.forward(obs, action)) continue;
    for (std::size_t i = 0; i < action.size(); ++i) {
      RACETICK_FUZZ_CHECK(std::isfinite(action[i]));
      RACETICK_FUZZ_CHECK(action[i] >= std::min(w.action_low[i], w.action_high[i]) - 1e-9);
      RACETICK_FUZZ_CHECK(action[i] <= std::max(w.action_low[i], w.action_high[i]) + 1e-9);
    }
  }
  return 0;
}
