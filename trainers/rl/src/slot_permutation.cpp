// Slot-permutation augmentation (docs/design.md#replay).
#include "m2as/trainers/rl/slot_permutation.h"

namespace m2as::trainers {

agents::Transitions permuted_copies(const envs::PerceivedEnv& env, const agents::Transitions& t, int64_t copies,
                                    uint64_t seed) {
  const int64_t B = t.size(), I = env.num_candidates();
  auto rep = t.index_select(torch::arange(B).repeat({copies}));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto p1 = at::rand({B * copies, I}, gen).argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  auto p2 = at::rand({B * copies, I}, gen).argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  rep.state = env.permute_candidates(rep.state, p1);
  // The old slot a now sits where p1 holds a; NOP (I) stays.
  auto where = p1.argsort(/*dim=*/int64_t{1}, /*descending=*/false);
  auto is_slot = rep.action < I;
  rep.action = torch::where(is_slot, where.gather(1, rep.action.clamp_max(I - 1).unsqueeze(1)).squeeze(1), rep.action);
  rep.next_state = env.permute_candidates(rep.next_state, p2);
  rep.next_mask = torch::cat({rep.next_mask.slice(1, 0, I).gather(1, p2), rep.next_mask.slice(1, I)}, 1);
  return rep;
}

}  // namespace m2as::trainers
