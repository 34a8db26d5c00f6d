// The PPO trainer (tools/train_ppo) learns its simple task, flying through one gate ahead, within a
// bounded number of environment steps: the deterministic policy, run through the runtime's own
// MlpPolicy from the exported weights, passes the gate on held-out episodes where the untrained one
// does not. Deterministic per seed, and the same data whatever the thread count.
#include <vector>

#include "support/catch.hpp"
#include "train_ppo/ppo_trainer.hpp"

using namespace racetick;
using namespace racetick::train_ppo;

namespace {

PpoConfig small_config(int threads) {
  PpoConfig c;
  c.envs = 8;
  c.threads = threads;
  c.steps_per_env = 64;
  c.minibatch = 256;
  return c;
}

}  // namespace

TEST_CASE("ppo_trainer: rollouts and updates are the same on one thread and on two") {
  PpoTrainer a(small_config(1), one_gate_task(), {}, 11), b(small_config(2), one_gate_task(), {}, 11);
  for (int i = 0; i < 2; ++i) {
    const IterationStats sa = a.iterate(), sb = b.iterate();
    CHECK(sa.mean_return == sb.mean_return);
  }
  CHECK(a.actor().params() == b.actor().params());
  CHECK(a.critic().params() == b.critic().params());
  CHECK(a.moments().mean == b.moments().mean);
}

// 60 iterations: since an episode also ends where the runtime's state machine would take over (tilt
// beyond 80 deg, a specific-force spike), the untrained policy's early crashes come sooner and 40
// iterations gave 9/20 (seed 1); 60 give 20/20 with the CLI's evaluation seeds.
TEST_CASE("ppo_trainer: learns to fly through one gate ahead within 60 iterations (61k env steps), seed 1") {
  PpoConfig c = small_config(2);
  c.envs = 16;
  c.learning_rate = 1e-3;
  c.hidden = 32;  // half the runtime's width: a quarter of the update's cost, learns as well here
  EnvConfig e = one_gate_task();
  PpoTrainer t(c, e, {}, 1);
  const PpoTrainer::Evaluation before = t.evaluate(20, 500);
  IterationStats last;
  while (t.iteration() < 60) last = t.iterate();
  const PpoTrainer::Evaluation after = t.evaluate(20, 500);
  INFO("before: finished " << before.finished << "/20, crashed " << before.crashed << "; after: finished "
                           << after.finished << "/20, crashed " << after.crashed << ", passes "
                           << after.mean_passes << ", finish " << after.mean_finish_s
                           << " s; last iteration success " << last.success_rate);
  CHECK(t.env_steps() == 60L * 16 * 64);
  CHECK(before.finished <= 4);
  CHECK(after.finished >= 15);
  CHECK(after.mean_finish_s < 4.0);
}
