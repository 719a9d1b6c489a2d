// libFuzzer harness: a pretraining checkpoint (trainers/vae/vae_checkpoint.h) read from a file, its model
// rebuilt and its optimizer and generator state restored, as `m2as pretrain --resume` and
// `m2as train --vae` do.
#include "fuzz_util.h"
#include "m2as/trainers/vae/vae_checkpoint.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  m2as::fuzz::with_and_without_crc_repair("checkpoint.pt", data, size, [](const std::string& path) {
    try {
      const auto ck = m2as::trainers::VaeCheckpoint::read(path);
      auto model = ck.make_model();
      torch::optim::Adam optimizer(model->parameters());
      ck.restore_optimizer(optimizer);
      at::Generator generator = at::make_generator<at::CPUGeneratorImpl>(0);
      ck.restore_generator(generator);
    } catch (const std::exception&) {
    }
  });
  return 0;
}
