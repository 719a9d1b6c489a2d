// The policy state's layout of docs/design.md#policy-state, written once: robot k's state is
// (μ_1..μ_I, D_1..D_I [, σ_1..σ_I] [, v_1..v_I] [, H_1..H_I] [, c_1..c_I] [, L_1..L_I]), a block per field, each
// holding the I candidate slots side by side. Its size, the per-slot block widths the equivariant DQN reads, the writer
// of one slot and the column map of a slot permutation all derive from the one list of blocks.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

namespace m2as::envs {

/// What one candidate slot of a policy state holds, the entries of every block.
struct SlotValues {
  const float* mu = nullptr;      ///< [D_z]: the PoI's mean μ
  const float* logvar = nullptr;  ///< [D_z]: its log-variance (read only when σ is in the state)
  double distance = 0;            ///< D: the normalised path distance
  int64_t observed = 0;           ///< bit m: modality m has observed the PoI (read only with visit bits)
  double entropy = 0;             ///< H(b_n) / log C: the team's class belief's entropy, in [0, 1] (read with entropy)
  const float* legs = nullptr;    ///< [I]: the distances from this slot's PoI to every slot's (read with legs)
};

/// Example: `StateLayout(4, 2, 3, /*include_sigma=*/true, /*include_visits=*/false).dim()` is
/// 4 · 2 + 4 + 4 · 2 = 20.
class StateLayout {
 public:
  /// What a block holds for each slot: μ (D_z values), D (1), σ = exp(½ log σ²) (D_z), visit bits (M), the class
  /// belief's normalised entropy H (1), the legs L (I: the normalised path distance from where the robot stops at this
  /// slot's PoI to every slot's PoI; a pairwise block, whose entries are themselves indexed by slot), the claims (M:
  /// bit m, a teammate of modality m chose this PoI earlier in the joint step; written by
  /// PerceivedEnv::claimed_states).
  enum class Field { kMean, kDistance, kSigma, kVisits, kEntropy, kClaims, kLegs };
  /// Slot i's entries of a block are the columns start + i · width + o, o < width.
  struct Block {
    Field field;
    int64_t width;
    int64_t start;
  };

  StateLayout() = default;
  /// I = `candidates` slots, latent size D_z = `latent_dim`, M = `num_modalities` visit bits; the legs block, when
  /// present, is the last.
  StateLayout(int candidates, int latent_dim, int num_modalities, bool include_sigma, bool include_visits,
              bool include_entropy = false, bool include_legs = false, bool include_claims = false);

  /// I: the candidate slots.
  int candidates() const { return candidates_; }
  /// S: the size of a state, Σ I · width over the blocks.
  int dim() const { return dim_; }
  /// The blocks in their order in the state.
  const std::vector<Block>& blocks() const { return blocks_; }
  /// The blocks' widths, {D_z, 1 [, D_z] [, M] [, 1] [, M] [, I]}: what the equivariant DQN reads per slot.
  std::vector<int64_t> block_widths() const;
  /// The last block is the pairwise legs block (what the equivariant DQN's set layer reads).
  bool has_legs() const { return !blocks_.empty() && blocks_.back().field == Field::kLegs; }
  /// The block of `field`, or null when the state has none.
  const Block* block(Field field) const;

  /// Writes slot `slot`'s entries into `row`, a state of dim() floats (padding: leave it 0).
  void write_slot(float* row, int slot, const SlotValues& values) const;

  /// The columns of the states with their slots reordered, int64 [B, S]: column c of row b reads
  /// column base(c) + stride(c) · perm[b][slot(c)] + offset(c) of the original, so that slot i takes
  /// what slot perm[b][i] held (perm int64 [B, I], one permutation per row; state.gather(1, ·)); in the
  /// pairwise legs block the offset is a slot too and reads perm[b][offset(c)].
  torch::Tensor permutation_columns(const torch::Tensor& perm) const;

 private:
  int candidates_ = 0, dim_ = 0;
  std::vector<Block> blocks_;
  torch::Tensor slot_, base_, stride_, offset_;  // int64 [S]: column c = base + stride · slot + offset
  torch::Tensor pairwise_;                       // bool [S]: the column's offset is a slot (the legs block)
};

}  // namespace m2as::envs
