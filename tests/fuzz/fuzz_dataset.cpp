// libFuzzer harness: the data set loader (data/dataset.h) on a file's bytes, then the split
// that pretraining makes of what it returns.
#include "fuzz_util.h"
#include "m2as/data/dataset.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  m2as::fuzz::with_and_without_crc_repair("data.pt", data, size, [](const std::string& path) {
    try {
      const m2as::data::Dataset ds = m2as::data::load_dataset(path);
      m2as::data::split_dataset(ds, 0.25, 1);
    } catch (const std::exception&) {
    }
  });
  return 0;
}
