// Tests of data/src/mnist_fashion.cpp, the `mnist-fashion` loader of docs/design.md#data-sets on fake files
// (pairing, determinism, the IDX and digits-JSON readers and their errors) and on the real files
// when they are installed.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <zlib.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "data/dataset_util.h"
#include "m2as/data/dataset.h"
#include "m2as/data/mnist_fashion.h"
#include "test_util.h"

namespace fs = std::filesystem;
using m2as::data::Dataset;
using m2as::testing::bit_equal;
using m2as::testing::error_of;
using m2as::testing::TempDir;

namespace {

constexpr int kPixels = 784;

void write_gz(const std::string& path, const std::vector<unsigned char>& bytes) {
  gzFile f = gzopen(path.c_str(), "wb");
  ASSERT_NE(f, nullptr) << path;
  if (!bytes.empty()) {
    ASSERT_EQ(gzwrite(f, bytes.data(), static_cast<unsigned>(bytes.size())), static_cast<int>(bytes.size()));
  }
  gzclose(f);
}

void put_be32(std::vector<unsigned char>& out, uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<unsigned char>(v >> s));
}

// A fake fashion-MNIST split: item i has pixel 0 = i, pixel 1 = 10·label, label = (7i + 3) % 10.
void write_fake_fashion(const fs::path& dir, const std::string& split, int items, uint32_t image_magic = 2051,
                        int pixel_bytes_short = 0, int label_count_delta = 0) {
  std::vector<unsigned char> img, lab;
  put_be32(img, image_magic);
  put_be32(img, items);
  put_be32(img, 28);
  put_be32(img, 28);
  put_be32(lab, 2049);
  put_be32(lab, items + label_count_delta);
  for (int i = 0; i < items; ++i) {
    const int label = (7 * i + 3) % 10;
    std::vector<unsigned char> px(kPixels, 128);
    px[0] = static_cast<unsigned char>(i);
    px[1] = static_cast<unsigned char>(10 * label);
    img.insert(img.end(), px.begin(), px.end());
    lab.push_back(static_cast<unsigned char>(label));
  }
  img.resize(img.size() - pixel_bytes_short);
  write_gz((dir / (split + "-images-idx3-ubyte.gz")).string(), img);
  write_gz((dir / (split + "-labels-idx1-ubyte.gz")).string(), lab);
}

// Fake npm digits: class c has c % 3 + 1 digits; digit j of class c has pixel 0 = c / 10,
// pixel 1 = j / 100. Formats vary on purpose (spacing, exponents, an extra key).
int write_fake_digits(const fs::path& cache) {
  const fs::path dir = m2as::data::mnist_digits_dir(cache.string());
  fs::create_directories(dir);
  int total = 0;
  for (int c = 0; c < 10; ++c) {
    std::ofstream out(dir / (std::to_string(c) + ".json"));
    out << (c == 4 ? "{\"name\": \"x\", \"n\": [1, {\"k\": null}], \"data\":\n[" : "{ \"data\": [");
    for (int j = 0; j < c % 3 + 1; ++j, ++total) {
      for (int p = 0; p < kPixels; ++p) {
        if (j || p) out << (p % 50 == 0 ? ",\n " : ",");
        if (p == 0)
          out << c / 10.0;
        else if (p == 1)
          out << (c == 2 && j == 1 ? "1e-2" : std::to_string(j / 100.0));
        else
          out << (p % 2 ? "0" : "0.5");
      }
    }
    out << "]}\n";
  }
  return total;
}

struct FakeSources {
  TempDir tmp;
  int digits = 0;
  FakeSources(int fashion_items = 60) {
    digits = write_fake_digits(tmp.path);
    write_fake_fashion(tmp.path, "train", fashion_items);
  }
  m2as::data::MnistFashionOptions options() const {
    return m2as::data::MnistFashionOptions().cache_dir(tmp.path.string()).fashion_dir(tmp.path.string());
  }
};

}  // namespace

TEST(MnistFashion, PairsShareTheClassAndUseEachFashionItemOnce) {
  FakeSources src;
  const auto [train, test] = m2as::data::make_mnist_fashion(src.options().test_fraction(0.25));
  EXPECT_EQ(train.modalities, (std::vector<std::string>{"mnist", "fashion"}));
  EXPECT_EQ(train.size() + test.size(), src.digits);
  EXPECT_EQ(test.size(), std::llround(src.digits * 0.25));
  EXPECT_EQ(train.dim("mnist"), 784);
  EXPECT_EQ(train.dim("fashion"), 784);
  std::set<int> fashion_ids;
  std::set<std::pair<int, int>> digit_ids;
  for (const Dataset* ds : {&train, &test}) {
    for (int64_t r = 0; r < ds->size(); ++r) {
      const int label = static_cast<int>(ds->labels[r].item<int64_t>());
      const auto m = ds->inputs.at("mnist")[r], f = ds->inputs.at("fashion")[r];
      EXPECT_EQ(std::lround(m[0].item<float>() * 10), label) << "row " << r;
      EXPECT_EQ(std::lround(f[1].item<float>() * 255 / 10), label) << "row " << r;
      EXPECT_FLOAT_EQ(f[2].item<float>(), 128.0f / 255.0f);
      EXPECT_FLOAT_EQ(m[2].item<float>(), 0.5f);
      const int id = static_cast<int>(std::lround(f[0].item<float>() * 255));
      EXPECT_EQ((7 * id + 3) % 10, label) << "fashion item " << id;
      EXPECT_TRUE(fashion_ids.insert(id).second) << "fashion item " << id << " used twice";
      digit_ids.insert({label, static_cast<int>(std::lround(m[1].item<float>() * 100))});
    }
  }
  EXPECT_EQ(static_cast<int>(digit_ids.size()), src.digits);  // every digit used once
}

TEST(MnistFashion, SameSeedSamePairsOtherSeedOtherPairs) {
  FakeSources src;
  const auto x = m2as::data::make_mnist_fashion(src.options().seed(5));
  const auto y = m2as::data::make_mnist_fashion(src.options().seed(5));
  const auto z = m2as::data::make_mnist_fashion(src.options().seed(6));
  EXPECT_TRUE(bit_equal(x.first.inputs.at("fashion"), y.first.inputs.at("fashion")));
  EXPECT_TRUE(bit_equal(x.second.labels, y.second.labels));
  // Different seed: with 6 fashion items per class for at most 3 digits, the pairs differ.
  auto sorted_fashion = [](const std::pair<Dataset, Dataset>& s) {
    return std::get<0>(torch::sort(
        torch::cat({s.first.inputs.at("fashion").select(1, 0), s.second.inputs.at("fashion").select(1, 0)})));
  };
  EXPECT_FALSE(torch::equal(sorted_fashion(x), sorted_fashion(z)));
}

TEST(MnistFashion, TooFewFashionItemsNamesTheClass) {
  FakeSources src(/*fashion_items=*/15);  // classes 3..9 get 1 or 2 items; class 2 needs 3
  EXPECT_ERROR_CONTAINS(m2as::data::make_mnist_fashion(src.options()), "mnist-fashion", "class 2", "at least 3",
                        "got 1");
}

TEST(MnistFashion, MissingDigitsFileNamesPathAndScript) {
  FakeSources src;
  const std::string missing = (fs::path(m2as::data::mnist_digits_dir(src.tmp.path.string())) / "3.json").string();
  fs::remove(missing);
  EXPECT_ERROR_CONTAINS(m2as::data::make_mnist_fashion(src.options()), missing,
                        "run scripts/get_mnist_fashion.sh " + src.tmp.path.string());
}

TEST(MnistFashion, MissingFashionFileNamesPathAndScript) {
  FakeSources src;
  const std::string missing = src.tmp.file("train-labels-idx1-ubyte.gz");
  fs::remove(missing);
  EXPECT_ERROR_CONTAINS(m2as::data::make_mnist_fashion(src.options()), missing,
                        "run scripts/get_mnist_fashion.sh " + src.tmp.path.string());
}

TEST(MnistFashion, DefaultFolderHintsAtTheScript) {
  TempDir tmp;
  const auto o = m2as::data::MnistFashionOptions().cache_dir(tmp.file("cache"));
  EXPECT_ERROR_CONTAINS(m2as::data::make_mnist_fashion(o), tmp.file("cache"), "0.json", "scripts/get_mnist_fashion.sh");
}

TEST(IdxFiles, ReadsPixelsOver255AndLabels) {
  TempDir tmp;
  write_fake_fashion(tmp.path, "t10k", 12);
  const auto f = m2as::data::read_fashion_mnist(tmp.path.string(), "t10k");
  ASSERT_EQ(f.images.sizes(), (std::vector<int64_t>{12, 784}));
  EXPECT_EQ(f.images.scalar_type(), torch::kFloat);
  EXPECT_EQ(f.images[11][0].item<float>(), 11.0f / 255.0f);
  EXPECT_EQ(f.images[0][2].item<float>(), 128.0f / 255.0f);
  EXPECT_TRUE(torch::equal(f.labels.slice(0, 0, 3), torch::tensor({3, 0, 7}, torch::kLong)));
}

TEST(IdxFiles, WrongMagicNamesFileAndNumbers) {
  TempDir tmp;
  write_fake_fashion(tmp.path, "train", 4, /*image_magic=*/2049);
  EXPECT_ERROR_CONTAINS(m2as::data::read_fashion_mnist(tmp.path.string()), tmp.file("train-images-idx3-ubyte.gz"),
                        "magic number 2051", "got 2049");
}

TEST(IdxFiles, TruncatedPixelsNameFileAndSizes) {
  TempDir tmp;
  write_fake_fashion(tmp.path, "train", 4, 2051, /*pixel_bytes_short=*/10);
  EXPECT_ERROR_CONTAINS(m2as::data::read_fashion_mnist(tmp.path.string()), tmp.file("train-images-idx3-ubyte.gz"),
                        "4 images of 28 × 28", std::to_string(4 * 784), "got " + std::to_string(4 * 784 - 10));
}

TEST(IdxFiles, LabelCountMismatchNamesBothFiles) {
  TempDir tmp;
  write_fake_fashion(tmp.path, "train", 4, 2051, 0, /*label_count_delta=*/1);
  EXPECT_ERROR_CONTAINS(m2as::data::read_fashion_mnist(tmp.path.string()), tmp.file("train-labels-idx1-ubyte.gz"),
                        "expected 4 labels", "got 5");
}

TEST(IdxFiles, NotGzipDataOrEmptyFileIsAnError) {
  TempDir tmp;
  write_fake_fashion(tmp.path, "train", 4);
  write_gz(tmp.file("train-images-idx3-ubyte.gz"), {});
  EXPECT_ERROR_CONTAINS(m2as::data::read_fashion_mnist(tmp.path.string()), tmp.file("train-images-idx3-ubyte.gz"),
                        "header", "got 0 bytes");
}

namespace {
std::string digits_error(const std::string& json_of_class_0) {
  TempDir tmp;
  write_fake_digits(tmp.path);
  const fs::path dir = m2as::data::mnist_digits_dir(tmp.path.string());
  std::ofstream(dir / "0.json") << json_of_class_0;
  return error_of([&] { m2as::data::read_mnist_digits(dir.string()); });
}
std::string zeros(int n, const std::string& sep = ",") {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? sep : "") + std::string("0");
  return s;
}
}  // namespace

TEST(DigitsJson, ReadsObjectBareAndNestedArrays) {
  TempDir tmp;
  write_fake_digits(tmp.path);
  const fs::path dir = m2as::data::mnist_digits_dir(tmp.path.string());
  std::ofstream(dir / "0.json") << " [[" << zeros(783) << ",1], [" << zeros(783) << ",0.25E0]] ";
  std::ofstream(dir / "1.json") << "{\"data\":[" << zeros(783) << ",1.0e-1]}";
  const auto d = m2as::data::read_mnist_digits(dir.string());
  EXPECT_EQ(d.images.size(0), 2 + 1 + 3 + 1 + 2 + 3 + 1 + 2 + 3 + 1);
  EXPECT_EQ(d.images[0][783].item<float>(), 1.0f);
  EXPECT_EQ(d.images[1][783].item<float>(), 0.25f);
  EXPECT_EQ(d.images[2][783].item<float>(), 0.1f);
  EXPECT_TRUE(torch::equal(d.labels.slice(0, 0, 4), torch::tensor({0, 0, 1, 2}, torch::kLong)));
}

TEST(DigitsJson, ErrorsNameFilePositionAndWhatWasFound) {
  const std::string bad_token = digits_error("{\"data\": [0, 0.5, x]}");
  EXPECT_NE(bad_token.find("0.json"), std::string::npos) << bad_token;
  EXPECT_NE(bad_token.find("line 1, column 19"), std::string::npos) << bad_token;
  EXPECT_NE(bad_token.find("last read: '0.5, x'"), std::string::npos) << bad_token;
  const std::string out_of_range = digits_error("{\"data\": [" + zeros(783) + ",1.5]}");
  EXPECT_NE(out_of_range.find("expected a pixel value in [0, 1], got 1.5"), std::string::npos) << out_of_range;
  const std::string count = digits_error("{\"data\": [" + zeros(785) + "]}");
  EXPECT_NE(count.find("multiple of 784 numbers"), std::string::npos) << count;
  EXPECT_NE(count.find("got 785"), std::string::npos) << count;
  const std::string cut = digits_error("{\"data\": [0, 0");
  EXPECT_NE(cut.find("unexpected end of input"), std::string::npos) << cut;
  const std::string no_key = digits_error("{\"pixels\": [0]}");
  EXPECT_NE(no_key.find("key 'data'"), std::string::npos) << no_key;
  const std::string trailing = digits_error("[" + zeros(784) + "] x");
  EXPECT_NE(trailing.find("expected end of input"), std::string::npos) << trailing;
  EXPECT_NE(digits_error("{\"data\": [nan]}").find("invalid literal"), std::string::npos);
  EXPECT_NE(digits_error("{\"data\": [0, \"a\"]}").find("expected a number, got \"a\""), std::string::npos);
}

// ---------------------------------------------------------------- the real files, when present

TEST(MnistFashionReal, LoadsTheInstalledFiles) {
  std::string cache;
  if (const char* env = std::getenv("M2AS_MNIST_FASHION_CACHE")) cache = env;
#ifdef M2AS_SOURCE_DIR
  if (cache.empty()) cache = std::string(M2AS_SOURCE_DIR) + "/.cache/mnist-fashion";
#endif
  if (cache.empty()) cache = ".cache/mnist-fashion";
  const auto o = m2as::data::MnistFashionOptions().cache_dir(cache);
  if (!fs::exists(fs::path(m2as::data::mnist_digits_dir(cache)) / "9.json") ||
      !fs::exists(fs::path(o.fashion_dir()) / "train-images-idx3-ubyte.gz")) {
    GTEST_SKIP() << "no mnist-fashion files in " << cache << " and " << o.fashion_dir()
                 << " (run scripts/get_mnist_fashion.sh " << cache << ")";
  }
  const auto [train, test] = m2as::data::make_mnist_fashion(o);
  EXPECT_EQ(train.size(), 9000);
  EXPECT_EQ(test.size(), 1000);
  for (const Dataset* ds : {&train, &test}) {
    for (const auto& m : {"mnist", "fashion"}) {
      EXPECT_EQ(ds->dim(m), 784);
      EXPECT_GE(ds->inputs.at(m).min().item<float>(), 0.0f);
      EXPECT_LE(ds->inputs.at(m).max().item<float>(), 1.0f);
    }
  }
  const auto counts = torch::bincount(torch::cat({train.labels, test.labels}), {}, 10);
  const std::vector<int64_t> npm_counts = {1001, 1127, 991, 1032, 980, 863, 1014, 1070, 944, 978};
  for (int c = 0; c < 10; ++c) EXPECT_EQ(counts[c].item<int64_t>(), npm_counts[c]) << c;
}
