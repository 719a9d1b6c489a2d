// TorchScript export of the M-headed DQN: the generated source mirrors MultiHeadDQNImpl op for
// op (addmm for Linear, as at::linear does for 2-D inputs; the same stable sort, slices and
// index_copy for the head dispatch; for the equivariant network the same slot reshapes, pools and
// concatenations), so Q-values and actions are equal, not just close.
#include "m2as/trainers/rl/policy_export.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>

#include "m2as/core/atomic_file.h"
#include "m2as/core/error.h"
#include "m2as/trainers/rl/rl_checkpoint.h"
#include "m2as/trainers/run/checkpoint_file.h"

namespace m2as::trainers {
namespace {

// Body lines applying the Linear layers of `module` (parameters `<module>_<i>_weight`) to `v`.
std::string mlp_lines(const std::string& module, const torch::nn::ModuleList& layers, const std::string& v,
                      bool activate_last) {
  std::string out;
  for (size_t i = 0; i < layers->size(); ++i) {
    std::string expr = fmt::format("torch.addmm(self.{0}_{1}_bias, {2}, self.{0}_{1}_weight.t())", module, i, v);
    if (activate_last || i + 1 < layers->size()) expr = "torch.relu(" + expr + ")";
    out += fmt::format("        {} = {}\n", v, expr);
  }
  return out;
}

}  // namespace

std::string policy_script_source(const torch_modules::MultiHeadDQN& net,
                                 const std::vector<std::string>& modality_names) {
  const auto& o = net->options();
  const int64_t M = o.num_heads(), A = o.num_actions();
  std::vector<std::string> names = modality_names;
  if (names.empty())
    for (int64_t m = 0; m < M; ++m) names.push_back(fmt::format("head{}", m));
  if (static_cast<int64_t>(names.size()) != M)
    throw Error(fmt::format("policy export: {} modality names for {} heads", names.size(), M));
  std::string src;
  src += fmt::format("    def state_dim(self) -> int:\n        return {}\n", o.state_dim());
  src += fmt::format("    def num_actions(self) -> int:\n        return {}\n", A);
  src += fmt::format("    def num_heads(self) -> int:\n        return {}\n", M);
  src += "    def modality_names(self) -> List[str]:\n        return [";
  for (int64_t m = 0; m < M; ++m) src += (m ? ", \"" : "\"") + names[m] + "\"";
  src += "]\n";
  const bool equivariant = o.architecture() == torch_modules::DQNArchitecture::kEquivariant;
  if (!equivariant) {
    src += "    def features(self, x: Tensor) -> Tensor:\n" + mlp_lines("trunk", net->trunk(), "x", true) +
           "        return x\n";
  } else {  // MultiHeadDQNImpl::equivariant_features
    const int64_t I = A - 1, H = net->trunk_out();
    const auto& blocks = o.candidate_blocks();
    const size_t per_slot = blocks.size() - (o.pairwise() ? 1 : 0);
    std::vector<std::string> parts;
    int64_t offset = 0;
    for (size_t b = 0; b < per_slot; ++b) {
      parts.push_back(fmt::format("state.narrow(1, {}, {}).reshape([B, {}, {}])", offset, I * blocks[b], I, blocks[b]));
      offset += I * blocks[b];
    }
    src += fmt::format(
               "    def features(self, state: Tensor) -> Tensor:\n"
               "        B = state.size(0)\n"
               "        x = torch.cat([{}], 2).reshape([B * {}, {}])\n",
               fmt::join(parts, ", "), I, net->slot_width()) +
           mlp_lines("trunk", net->trunk(), "x", true) +
           fmt::format(
               "        phi = x.view([B, {0}, {1}])\n"
               "        context = torch.cat([phi.mean(1), phi.amax(1)], 1)\n"
               "        tokens = torch.cat([phi, self.nop.view([1, 1, {1}]).expand([B, 1, {1}])], 1)\n",
               I, H);
    if (o.pairwise())  // the set layer
      src += fmt::format(
          "        legs = state.narrow(1, {0}, {1}).reshape([B, {2}, {2}, 1])\n"
          "        s = torch.addmm(self.set_bias, x, self.set_self.t()).view([B, {2}, 1, {3}])\n"
          "        o = torch.mm(x, self.set_other.t()).view([B, 1, {2}, {3}])\n"
          "        message = torch.relu(s + o + legs * self.set_leg.view([1, 1, 1, {3}])).mean(2)\n"
          "        messages = torch.cat([message, message.mean(1, keepdim=True)], 1)\n"
          "        tokens = torch.cat([tokens, messages], 2)\n",
          offset, I * I, I, H);
    src += fmt::format("        return torch.cat([tokens, context.unsqueeze(1).expand([B, {}, {}])], 2)\n", A, 2 * H);
  }
  std::vector<std::string> all;
  for (int64_t m = 0; m < M; ++m) {
    src += fmt::format("    def head_{}(self, h: Tensor) -> Tensor:\n", m);
    if (equivariant) src += fmt::format("        n = h.size(0)\n        h = h.reshape([n * {}, h.size(2)])\n", A);
    src += mlp_lines(fmt::format("head{}", m), net->head(m), "h", false);
    if (!equivariant)
      src += "        return h\n";
    else if (o.reward_head())  // MultiHeadDQNImpl::head_forward: Q = R̂ + Ĉ
      src += fmt::format("        return h.view([n, {}, 2]).sum(2)\n", A);
    else
      src += fmt::format("        return h.view([n, {}])\n", A);
    all.push_back(fmt::format("self.head_{}(h)", m));
  }
  src += fmt::format(
      "    def forward_all(self, state: Tensor) -> Tensor:\n"
      "        h = self.features(state)\n"
      "        return torch.stack([{}], 1)\n",
      fmt::join(all, ", "));
  src += "    def forward(self, state: Tensor, modality: Tensor) -> Tensor:\n";
  if (o.dispatch() == torch_modules::HeadDispatch::kGather) {
    src += fmt::format(
        "        q = self.forward_all(state)\n"
        "        return q.gather(1, modality.view(-1, 1, 1).expand(-1, 1, {})).squeeze(1)\n",
        A);
  } else {
    src += fmt::format(
        "        h = self.features(state)\n"
        "        order = torch.sort(modality, dim=0, stable=True)[1]\n"
        "        counts = torch.bincount(modality, minlength={0})\n"
        "        assert counts.size(0) == {0}, \"a modality index is >= num_heads = {0}\"\n"
        "        rows = torch.index_select(h, 0, order)\n"
        "        parts: List[Tensor] = []\n"
        "        start = 0\n",
        M);
    for (int64_t m = 0; m < M; ++m)
      src += fmt::format(
          "        c = int(counts[{0}])\n"
          "        if c > 0:\n"
          "            parts.append(self.head_{0}(rows.narrow(0, start, c)))\n"
          "        start += c\n",
          m);
    src += fmt::format(
        "        if len(parts) == 0:\n"
        "            return torch.zeros([0, {}], dtype=h.dtype)\n"
        "        q = parts[0] if len(parts) == 1 else torch.cat(parts, 0)\n"
        "        return torch.zeros_like(q).index_copy(0, order, q)\n",
        A);
  }
  src +=
      "    def act(self, state: Tensor, modality: Tensor, mask: Tensor) -> Tensor:\n"
      "        q = self.forward(state, modality)\n"
      "        return torch.argmax(q.masked_fill(torch.logical_not(mask), float(\"-inf\")), 1)\n";
  return src;
}

torch::jit::Module export_policy_module(const torch_modules::MultiHeadDQN& net,
                                        const std::vector<std::string>& modality_names) {
  torch::jit::Module module("m2as_MultiHeadDQN");
  for (const auto& p : net->named_parameters()) {
    std::string name = p.key();
    std::replace(name.begin(), name.end(), '.', '_');
    module.register_parameter(name, p.value().detach().clone(), /*is_buffer=*/false);
  }
  module.define(policy_script_source(net, modality_names));
  return module;
}

void export_policy(const torch_modules::MultiHeadDQN& net, const std::string& path,
                   const std::vector<std::string>& modality_names) {
  auto module = export_policy_module(net, modality_names);
  save_module(module, path, "policy export");
}

void run_export_policy(const std::string& checkpoint, const std::string& out) {
  const auto run = RLCheckpoint::read(checkpoint).restore();
  export_policy(run.agent->online(), out, run.vae->modality_names());
  fmt::print(stderr, "export: {} (round {}) -> {}\n", checkpoint, run.round, out);
}

}  // namespace m2as::trainers
