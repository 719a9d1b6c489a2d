// TorchScript export of the M²VAE: the generated source mirrors M2VAEImpl op for op (addmm for
// Linear, as at::linear does for 2-D inputs), so outputs are equal, not just close.
#include "m2as/trainers/vae/vae_export.h"

#include <fmt/format.h>

#include <filesystem>
#include <sstream>

#include "m2as/core/error.h"
#include "m2as/trainers/run/checkpoint_file.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

namespace m2as::trainers {
namespace {

std::string param(const std::string& module, size_t layer, const char* kind) {
  return fmt::format("self.{}_{}_{}", module, layer, kind);
}

// Body lines applying an MLP (ModuleList of Linear) to variable `v`.
std::string mlp_lines(const std::string& module, const torch::nn::ModuleList& layers, const std::string& v,
                      bool activate_last) {
  std::string out;
  for (size_t i = 0; i < layers->size(); ++i) {
    std::string expr =
        fmt::format("torch.addmm({}, {}, {}.t())", param(module, i, "bias"), v, param(module, i, "weight"));
    if (activate_last || i + 1 < layers->size()) expr = "torch.relu(" + expr + ")";
    out += fmt::format("        {} = {}\n", v, expr);
  }
  return out;
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string out = "[";
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", \"" : "\"") + names[i] + "\"";
  return out + "]";
}

}  // namespace

std::string vae_script_source(const torch_modules::M2VAE& model) {
  const auto& names = model->modality_names();
  const int64_t M = model->num_modalities(), D = model->options().latent_dim();
  const torch_modules::Fusion fusion = model->options().fusion();
  std::string src;
  src += fmt::format("    def modality_names(self) -> List[str]:\n        return {}\n", quoted_list(names));
  src +=
      fmt::format("    def subset_names(self) -> List[str]:\n        return {}\n", quoted_list(model->subset_names()));
  src += fmt::format("    def latent_dim(self) -> int:\n        return {}\n", D);
  for (int64_t m = 0; m < M; ++m) {
    src += fmt::format("    def trunk_{}(self, x: Tensor) -> Tensor:\n", names[m]);
    src += mlp_lines("trunk_" + names[m], model->trunk(m), "x", true) + "        return x\n";
    src += fmt::format("    def decode_{}(self, z: Tensor) -> Tensor:\n", names[m]);
    src += mlp_lines("decoder_" + names[m], model->decoder(m), "z", false) + "        return torch.sigmoid(z)\n";
  }
  for (size_t i = 0; i < model->subsets().size(); ++i) {
    if (!model->has_head(model->subsets()[i])) continue;
    const auto& s = model->subset_names()[i];
    src += fmt::format("    def head_{}(self, h: Tensor) -> Tuple[Tensor, Tensor]:\n", s);
    src += mlp_lines("head_" + s, model->head(static_cast<int64_t>(i)), "h", false);
    src += fmt::format("        return h[:, :{}], h[:, {}:]\n", D, D);
  }
  // Product of experts with the prior, in the order of m2as::product_of_experts.
  src +=
      "    def poe(self, experts: List[Tuple[Tensor, Tensor]]) -> Tuple[Tensor, Tensor]:\n"
      "        precision = torch.exp(-experts[0][1])\n"
      "        weighted = experts[0][0] * precision\n"
      "        for i in range(1, len(experts)):\n"
      "            p = torch.exp(-experts[i][1])\n"
      "            precision = precision + p\n"
      "            weighted = weighted + experts[i][0] * p\n"
      "        precision = precision + 1.0\n"
      "        return weighted / precision, -torch.log(precision)\n"
      "    def mixture(self, parts: List[Tuple[Tensor, Tensor]]) -> Tuple[Tensor, Tensor]:\n"
      "        k = float(len(parts))\n"
      "        mean = parts[0][0] / k\n"
      "        second = (torch.exp(parts[0][1]) + torch.pow(parts[0][0], 2)) / k\n"
      "        for i in range(1, len(parts)):\n"
      "            mean = mean + parts[i][0] / k\n"
      "            second = second + (torch.exp(parts[i][1]) + torch.pow(parts[i][0], 2)) / k\n"
      "        return mean, torch.log(torch.clamp_min(second - torch.pow(mean, 2), 1e-12))\n";
  for (size_t i = 0; i < model->subsets().size(); ++i) {
    const torch_modules::SubsetMask s = model->subsets()[i];
    const auto members = torch_modules::subset_members(s);
    std::vector<std::string> args, feats;
    for (int m : members) {
      args.push_back(names[m] + ": Tensor");
      feats.push_back(fmt::format("self.trunk_{}({})", names[m], names[m]));
    }
    src += fmt::format("    def encode_{}(self, {}) -> Tuple[Tensor, Tensor]:\n", model->subset_names()[i],
                       fmt::join(args, ", "));
    if (fusion == torch_modules::Fusion::kSubsetEncoders) {
      src += members.size() == 1 ? fmt::format("        return self.head_{}({})\n", model->subset_names()[i], feats[0])
                                 : fmt::format("        return self.head_{}(torch.cat([{}], 1))\n",
                                               model->subset_names()[i], fmt::join(feats, ", "));
      continue;
    }
    for (size_t j = 0; j < members.size(); ++j)
      src += fmt::format("        e_{} = self.head_{}({})\n", names[members[j]], names[members[j]], feats[j]);
    auto product = [&](torch_modules::SubsetMask t) {
      std::vector<std::string> es;
      for (int m : torch_modules::subset_members(t)) es.push_back("e_" + names[m]);
      return fmt::format("self.poe([{}])", fmt::join(es, ", "));
    };
    if (fusion == torch_modules::Fusion::kPoE) {
      src += "        return " + product(s) + "\n";
    } else {
      std::vector<std::string> parts;
      for (torch_modules::SubsetMask t : model->subsets())
        if ((t & s) == t) parts.push_back(product(t));
      src += fmt::format("        return self.mixture([{}])\n", fmt::join(parts, ", "));
    }
  }
  return src;
}

torch::jit::Module export_vae_module(const torch_modules::M2VAE& model) {
  torch::jit::Module module("m2as_M2VAE");
  for (const auto& p : model->named_parameters()) {
    std::string name = p.key();
    std::replace(name.begin(), name.end(), '.', '_');
    module.register_parameter(name, p.value().detach().clone(), /*is_buffer=*/false);
  }
  module.define(vae_script_source(model));
  return module;
}

void export_vae(const torch_modules::M2VAE& model, const std::string& path) {
  auto module = export_vae_module(model);
  save_module(module, path, "TorchScript export");
}

void run_export_vae(const std::string& checkpoint, const std::string& out) {
  auto ck = VaeCheckpoint::read(checkpoint);
  export_vae(ck.make_model(), out);
  fmt::print(stderr, "export: {} (epoch {}) -> {}\n", checkpoint, ck.epoch(), out);
}

}  // namespace m2as::trainers
