// Tests of data/: the stored form of docs/design.md#data-sets (round trip, validation messages, atomic save, Python
// interop), split_dataset, the `mog` generator and the `mnist-fashion` loader on fake files.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>
#include <zlib.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "m2as/data/mnist_fashion.h"
#include "m2as/data/mog.h"

namespace fs = std::filesystem;
using m2as::data::Dataset;
using m2as::data::DatasetSchema;

namespace {

// A fresh folder under the system temp dir, removed with everything in it at scope end.
struct TempDir {
  fs::path path;
  TempDir() {
    static std::atomic<int> counter{0};
    path =
        fs::temp_directory_path() / ("m2as_test_data_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// The message of the m2as::Error `f` throws, or a marker when it throws nothing / something else.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const m2as::Error& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("<not an m2as::Error: ") + e.what() + ">";
  }
  return "<no error>";
}

#define EXPECT_ERROR_CONTAINS(statement, ...)                                                  \
  do {                                                                                         \
    const std::string msg_ = error_of([&] { statement; });                                     \
    EXPECT_NE(msg_.rfind("m2as: ", 0), 0u) << "the program name is main's to print: " << msg_; \
    for (const std::string& part_ : std::vector<std::string>{__VA_ARGS__}) {                   \
      EXPECT_NE(msg_.find(part_), std::string::npos) << "'" << part_ << "' not in: " << msg_;  \
    }                                                                                          \
  } while (0)

// 6 rows, modalities `b` (3) then `a` (2) — deliberately not in sorted order.
Dataset small_dataset(int64_t n = 6) {
  Dataset ds;
  ds.modalities = {"b", "a"};
  ds.inputs["b"] = torch::arange(n * 3, torch::kFloat).reshape({n, 3}).div(7.0);
  ds.inputs["a"] = torch::arange(n * 2, torch::kFloat).reshape({n, 2}).mul(-1.5);
  ds.labels = torch::arange(n, torch::kLong).remainder(4);
  return ds;
}

void write_bytes(const std::string& path, const std::vector<char>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Stores an arbitrary dict with pickle_save, bypassing save_dataset's validation.
void save_dict(const std::string& path, const c10::Dict<std::string, at::Tensor>& dict) {
  write_bytes(path, torch::pickle_save(c10::IValue(dict)));
}

c10::Dict<std::string, at::Tensor> good_dict(int64_t n = 5) {
  c10::Dict<std::string, at::Tensor> d;
  d.insert("a", torch::rand({n, 2}));
  d.insert("label", torch::arange(n, torch::kLong));
  return d;
}

bool bit_equal(const torch::Tensor& x, const torch::Tensor& y) {
  return x.scalar_type() == y.scalar_type() && x.sizes() == y.sizes() &&
         std::memcmp(x.contiguous().data_ptr(), y.contiguous().data_ptr(), x.nbytes()) == 0;
}

}  // namespace

// ---------------------------------------------------------------- stored form

TEST(StoredForm, RoundTripIsExact) {
  TempDir tmp;
  Dataset ds = small_dataset();
  // Values that a lossy path would change: -0, denormals, extremes, a non-representable decimal.
  auto a = ds.inputs["a"];
  a[0][0] = -0.0f;
  a[0][1] = std::numeric_limits<float>::denorm_min();
  a[1][0] = std::numeric_limits<float>::max();
  a[1][1] = 0.1f;
  ds.labels[5] = int64_t(1) << 40;
  const std::string path = tmp.file("train.pt");
  m2as::data::save_dataset(ds, path);
  const Dataset back = m2as::data::load_dataset(path);
  EXPECT_EQ(back.modalities, (std::vector<std::string>{"b", "a"}));  // file order kept
  ASSERT_EQ(back.inputs.size(), 2u);
  EXPECT_TRUE(bit_equal(back.inputs.at("a"), ds.inputs.at("a")));
  EXPECT_TRUE(bit_equal(back.inputs.at("b"), ds.inputs.at("b")));
  EXPECT_TRUE(bit_equal(back.labels, ds.labels));
  EXPECT_TRUE(std::signbit(back.inputs.at("a")[0][0].item<float>()));
  EXPECT_EQ(back.dim("b"), 3);
  EXPECT_EQ(back.size(), 6);
}

TEST(StoredForm, SchemaGivesTheModalityOrder) {
  TempDir tmp;
  const std::string path = tmp.file("x.pt");
  m2as::data::save_dataset(small_dataset(), path);
  DatasetSchema schema;
  schema.modalities = {{"a", 2}, {"b", 3}};
  EXPECT_EQ(m2as::data::load_dataset(path, schema).modalities, (std::vector<std::string>{"a", "b"}));
}

TEST(StoredForm, SavedViewsStoreOnlyTheirRows) {
  TempDir tmp;
  Dataset big = small_dataset(1000);
  Dataset view = big;
  for (auto& [k, t] : view.inputs) t = t.slice(0, 10, 12);
  view.labels = big.labels.slice(0, 10, 12);
  const std::string path = tmp.file("v.pt");
  m2as::data::save_dataset(view, path);
  EXPECT_LT(fs::file_size(path), 4000u);
  const Dataset back = m2as::data::load_dataset(path);
  EXPECT_TRUE(bit_equal(back.inputs.at("b"), big.inputs.at("b").slice(0, 10, 12)));
}

TEST(StoredForm, MissingLabelNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("nolabel.pt");
  c10::Dict<std::string, at::Tensor> d;
  d.insert("a", torch::rand({4, 2}));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "int64", "keys: a");
}

TEST(StoredForm, LabelNotInt64NamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("l32.pt");
  auto d = good_dict();
  d.insert_or_assign("label", torch::arange(5, torch::kInt));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "expected int64 [N]", "got int32 [5]");
}

TEST(StoredForm, LabelOfWrongRankNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("l2d.pt");
  auto d = good_dict();
  d.insert_or_assign("label", torch::zeros({5, 1}, torch::kLong));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "got int64 [5, 1]");
}

TEST(StoredForm, ModalityNotFloat32NamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("f64.pt");
  auto d = good_dict();
  d.insert_or_assign("a", torch::rand({5, 2}, torch::kDouble));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'a'", "float32 [N, D]", "got float64 [5, 2]");
}

TEST(StoredForm, ModalityOfWrongRankNamesFileAndKey) {
  TempDir tmp;
  for (const auto& t : {torch::rand({5}), torch::rand({5, 2, 1})}) {
    const std::string path = tmp.file("rank" + std::to_string(t.dim()) + ".pt");
    auto d = good_dict();
    d.insert_or_assign("a", t);
    save_dict(path, d);
    EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'a'", "float32 [N, D]",
                          m2as::data::describe_tensor(t));
  }
}

TEST(StoredForm, MismatchedRowsNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("rows.pt");
  auto d = good_dict(5);
  d.insert("b", torch::rand({4, 3}));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'b'", "N = 5", "got float32 [4, 3]");
}

TEST(StoredForm, NaNNamesFileKeyAndRow) {
  TempDir tmp;
  const std::string path = tmp.file("nan.pt");
  auto d = good_dict();
  auto a = torch::rand({5, 2});
  a[3][1] = std::nanf("");
  d.insert_or_assign("a", a);
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'a'", "finite", "NaN in row 3");
}

TEST(StoredForm, InfNamesFileKeyAndRow) {
  TempDir tmp;
  const std::string path = tmp.file("inf.pt");
  auto d = good_dict();
  auto a = torch::rand({5, 2});
  a[2][0] = -std::numeric_limits<float>::infinity();
  d.insert_or_assign("a", a);
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'a'", "finite", "Inf in row 2");
}

TEST(StoredForm, NegativeLabelNamesFileKeyAndRow) {
  TempDir tmp;
  const std::string path = tmp.file("neg.pt");
  auto d = good_dict();
  d.insert_or_assign("label", torch::tensor({0, 1, 2, -7, 1}, torch::kLong));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", ">= 0", "got -7 in row 3");
}

TEST(StoredForm, ZeroRowsNamesFile) {
  TempDir tmp;
  const std::string path = tmp.file("empty.pt");
  c10::Dict<std::string, at::Tensor> d;
  d.insert("a", torch::rand({0, 2}));
  d.insert("label", torch::zeros({0}, torch::kLong));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "at least one row");
}

TEST(StoredForm, ValueThatIsNotADictNamesFile) {
  TempDir tmp;
  const std::string path = tmp.file("tensor.pt");
  write_bytes(path, torch::pickle_save(c10::IValue(torch::rand({3}))));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "expected a dict of string -> tensor",
                        "got a value of type Tensor");
}

TEST(StoredForm, NonTensorValueNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("int.pt");
  c10::Dict<std::string, int64_t> d;
  d.insert("label", 3);
  write_bytes(path, torch::pickle_save(c10::IValue(d)));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "expected a tensor",
                        "got a value of type Int");
}

TEST(StoredForm, GarbageBytesAreNotAReadableFile) {
  TempDir tmp;
  const std::string path = tmp.file("garbage.pt");
  write_bytes(path, std::vector<char>(1000, '\x5a'));
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "not a readable data set file");
  const std::string msg = error_of([&] { m2as::data::load_dataset(path); });
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "no C++ backtrace in user messages: " << msg;
}

TEST(StoredForm, TruncatedFileIsNotAReadableFile) {
  TempDir tmp;
  const std::string path = tmp.file("cut.pt");
  m2as::data::save_dataset(small_dataset(), path);
  std::vector<char> bytes = read_bytes(path);
  bytes.resize(bytes.size() / 2);
  write_bytes(path, bytes);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "not a readable data set file");
}

TEST(StoredForm, NonexistentPathNamesIt) {
  const std::string path = "/nonexistent/m2as/train.pt";
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "No such file");
}

TEST(StoredForm, SchemaNameMismatchNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("s.pt");
  m2as::data::save_dataset(small_dataset(), path);
  DatasetSchema schema;
  schema.modalities = {{"a", 2}, {"c", 3}};
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path, schema), path, "'c'", "float32 [N, 3]", "no such key",
                        "keys: b, a, label");
}

TEST(StoredForm, SchemaSizeMismatchNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("s.pt");
  m2as::data::save_dataset(small_dataset(), path);
  DatasetSchema schema;
  schema.modalities = {{"b", 4}, {"a", 2}};
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path, schema), path, "'b'", "expected float32 [N, 4]",
                        "got float32 [6, 3]");
}

TEST(StoredForm, ModalityNotInSchemaNamesFileAndKey) {
  TempDir tmp;
  const std::string path = tmp.file("s.pt");
  m2as::data::save_dataset(small_dataset(), path);
  DatasetSchema schema;
  schema.modalities = {{"a", 2}};
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path, schema), path, "'b'", "schema");
}

TEST(StoredForm, SaveReplacesTheFileAndLeavesNoTemporary) {
  TempDir tmp;
  const std::string path = tmp.file("train.pt");
  m2as::data::save_dataset(small_dataset(6), path);
  const Dataset second = small_dataset(9);
  m2as::data::save_dataset(second, path);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path), fs::directory_iterator()), 1);
  const Dataset back = m2as::data::load_dataset(path);
  EXPECT_EQ(back.size(), 9);
  EXPECT_TRUE(bit_equal(back.inputs.at("b"), second.inputs.at("b")));
}

TEST(StoredForm, FailedSaveLeavesTheGoodFileUntouched) {
  TempDir tmp;
  const std::string path = tmp.file("train.pt");
  m2as::data::save_dataset(small_dataset(), path);
  const std::vector<char> before = read_bytes(path);

  Dataset bad = small_dataset();
  bad.inputs["a"][0][0] = std::nanf("");
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(bad, path), path, "'a'", "NaN");
  Dataset empty = small_dataset(0);
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(empty, path), path, "0 rows");
  // The written file cannot replace its target: a folder of that name is in the way. Its
  // temporary file is removed again.
  const std::string blocked = tmp.file("blocked.pt");
  fs::create_directories(blocked);
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(small_dataset(9), blocked), blocked, "cannot replace");

  EXPECT_EQ(read_bytes(path), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(tmp.path), fs::directory_iterator()), 2);
}

TEST(StoredForm, SaveIntoMissingFolderNamesTheFolder) {
  TempDir tmp;
  const std::string path = tmp.file("no/such/folder/train.pt");
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(small_dataset(), path), path, tmp.file("no/such/folder"),
                        "no such folder");
  EXPECT_FALSE(fs::exists(tmp.file("no")));
}

TEST(StoredForm, SaveValidatesModalityList) {
  TempDir tmp;
  Dataset ds = small_dataset();
  ds.modalities = {"b"};  // `a` is in inputs but not listed
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(ds, tmp.file("x.pt")), "'a'", "extra");
  ds.modalities = {"b", "a", "c"};
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(ds, tmp.file("x.pt")), "'c'", "got none");
  ds.modalities = {"b", "a", "label"};
  EXPECT_ERROR_CONTAINS(m2as::data::save_dataset(ds, tmp.file("x.pt")), "'label'");
}

namespace {
// Runs `command`, returns (exit status, stdout).
std::pair<int, std::string> run(const std::string& command) {
  std::string out;
  FILE* p = ::popen(command.c_str(), "r");
  if (!p) return {-1, out};
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  return {::pclose(p), out};
}
}  // namespace

TEST(StoredForm, PythonTorchLoadReadsItAndCxxReadsTorchSave) {
  const std::string python = "/usr/bin/python3";
  if (!fs::exists(python)) GTEST_SKIP() << "no " << python;
  TempDir tmp;
  const Dataset ds = small_dataset();
  const std::string ours = tmp.file("ours.pt"), theirs = tmp.file("theirs.pt");
  m2as::data::save_dataset(ds, ours);
  {
    std::ofstream py(tmp.file("check.py"));
    py << "import sys\n"
          "try:\n"
          "    import torch\n"
          "except ImportError:\n"
          "    print('no torch')\n"
          "    sys.exit(0)\n"
          "d = torch.load(sys.argv[1])\n"
          "print(type(d).__name__)\n"
          "for k, t in d.items():\n"
          "    print(k, str(t.dtype), list(t.shape), repr(float(t.double().sum())))\n"
          "torch.save({'x': torch.arange(6, dtype=torch.float32).reshape(3, 2) / 4,\n"
          "            'label': torch.tensor([2, 0, 1])}, sys.argv[2])\n";
  }
  const auto [status, out] = run(python + " " + tmp.file("check.py") + " " + ours + " " + theirs);
  ASSERT_EQ(status, 0) << out;
  if (out == "no torch\n") GTEST_SKIP() << python << " has no torch (Debian package python3-torch)";
  auto sum = [](const torch::Tensor& t) { return t.to(torch::kDouble).sum().item<double>(); };
  std::istringstream lines(out);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(line, "dict");
  const std::vector<std::tuple<std::string, std::string, std::string, double>> expected = {
      {"b", "torch.float32", "[6, 3]", sum(ds.inputs.at("b"))},
      {"a", "torch.float32", "[6, 2]", sum(ds.inputs.at("a"))},
      {"label", "torch.int64", "[6]", sum(ds.labels)}};
  for (const auto& [key, dtype, shape, checksum] : expected) {
    ASSERT_TRUE(std::getline(lines, line)) << out;
    std::istringstream fields(line);
    std::string k, dt, rest;
    fields >> k >> dt;
    std::getline(fields, rest);
    EXPECT_EQ(k, key) << out;
    EXPECT_EQ(dt, dtype) << out;
    const auto close = rest.rfind(']');
    ASSERT_NE(close, std::string::npos) << out;
    EXPECT_EQ(rest.substr(1, close), shape) << out;
    EXPECT_NEAR(std::stod(rest.substr(close + 1)), checksum, 1e-9 * (1 + std::abs(checksum))) << out;
  }
  const Dataset back = m2as::data::load_dataset(theirs);
  EXPECT_EQ(back.modalities, std::vector<std::string>{"x"});
  EXPECT_TRUE(bit_equal(back.inputs.at("x"), torch::arange(6, torch::kFloat).reshape({3, 2}) / 4));
  EXPECT_TRUE(bit_equal(back.labels, torch::tensor({2, 0, 1}, torch::kLong)));
}

// ---------------------------------------------------------------- Dataset

TEST(DatasetRows, SelectTakesRowsInIndexOrder) {
  const Dataset ds = small_dataset();
  const Dataset s = ds.select(torch::tensor({4, 1, 4}, torch::kLong));
  EXPECT_EQ(s.modalities, ds.modalities);
  EXPECT_EQ(s.size(), 3);
  EXPECT_TRUE(torch::equal(s.inputs.at("b")[0], ds.inputs.at("b")[4]));
  EXPECT_TRUE(torch::equal(s.inputs.at("a")[1], ds.inputs.at("a")[1]));
  EXPECT_TRUE(torch::equal(s.labels, torch::tensor({0, 1, 0}, torch::kLong)));
}

TEST(DatasetRows, SelectOutOfRangeSaysTheRange) {
  const Dataset ds = small_dataset();
  EXPECT_ERROR_CONTAINS(ds.select(torch::tensor({0, 6}, torch::kLong)), "'index'", "[0, 6)", "[0, 6]");
  EXPECT_ERROR_CONTAINS(ds.select(torch::tensor({0.5})), "'index'", "got float32 [1]");
}

TEST(DatasetRows, DimOfUnknownModalityNamesIt) {
  EXPECT_EQ(small_dataset().dim("a"), 2);
  EXPECT_ERROR_CONTAINS(small_dataset().dim("z"), "'z'", "b, a");
}

// ---------------------------------------------------------------- split

TEST(Split, TestGetsRoundedFractionAndTheRowsArePartitioned) {
  Dataset ds = small_dataset(1000);
  ds.labels = torch::arange(1000, torch::kLong);  // row ids
  const auto [train, test] = m2as::data::split_dataset(ds, 0.1234, 7);
  EXPECT_EQ(test.size(), 123);
  EXPECT_EQ(train.size(), 877);
  const auto all = std::get<0>(torch::sort(torch::cat({train.labels, test.labels})));
  EXPECT_TRUE(torch::equal(all, torch::arange(1000, torch::kLong)));
  // Rows stay together: `b` of id i is still arange/7 of row i.
  EXPECT_TRUE(torch::equal(test.inputs.at("b"), ds.inputs.at("b").index_select(0, test.labels)));
  // Shuffled, not the first rows.
  EXPECT_FALSE(torch::equal(test.labels, torch::arange(123, torch::kLong)));
}

TEST(Split, PositiveFractionGivesAtLeastOneTestRow) {
  const auto [train, test] = m2as::data::split_dataset(small_dataset(10), 0.01, 1);
  EXPECT_EQ(test.size(), 1);
  EXPECT_EQ(train.size(), 9);
  const auto [train0, test0] = m2as::data::split_dataset(small_dataset(10), 0.0, 1);
  EXPECT_EQ(test0.size(), 0);
  EXPECT_EQ(train0.size(), 10);
}

TEST(Split, SameSeedSameSplitOtherSeedOther) {
  Dataset ds = small_dataset(500);
  ds.labels = torch::arange(500, torch::kLong);
  const auto s1 = m2as::data::split_dataset(ds, 0.2, 3);
  const auto s2 = m2as::data::split_dataset(ds, 0.2, 3);
  const auto s3 = m2as::data::split_dataset(ds, 0.2, 4);
  EXPECT_TRUE(torch::equal(s1.second.labels, s2.second.labels));
  EXPECT_TRUE(torch::equal(s1.first.labels, s2.first.labels));
  EXPECT_FALSE(torch::equal(s1.second.labels, s3.second.labels));
}

TEST(Split, FractionOutsideUnitIntervalIsRefused) {
  EXPECT_ERROR_CONTAINS(m2as::data::split_dataset(small_dataset(), 1.5, 1), "test_fraction", "[0, 1]", "1.5");
  EXPECT_ERROR_CONTAINS(m2as::data::split_dataset(small_dataset(), -0.1, 1), "test_fraction");
}

// ---------------------------------------------------------------- mog

namespace {

struct MogStats {
  torch::Tensor a, b, labels;                // train and test together
  torch::Tensor mean_a, mean_b, sd_a, sd_b;  // [10, 2] per class
};

const std::pair<Dataset, Dataset>& default_mog() {
  static const auto sets = m2as::data::make_mog();
  return sets;
}

const MogStats& default_stats() {
  static const MogStats s = [] {
    const auto& [train, test] = default_mog();
    MogStats m;
    m.a = torch::cat({train.inputs.at("a"), test.inputs.at("a")}).to(torch::kDouble);
    m.b = torch::cat({train.inputs.at("b"), test.inputs.at("b")}).to(torch::kDouble);
    m.labels = torch::cat({train.labels, test.labels});
    m.mean_a = torch::zeros({10, 2}, torch::kDouble);
    m.mean_b = torch::zeros_like(m.mean_a);
    m.sd_a = torch::zeros_like(m.mean_a);
    m.sd_b = torch::zeros_like(m.mean_a);
    for (int64_t c = 0; c < 10; ++c) {
      const auto rows = (m.labels == c).nonzero().view(-1);
      const auto xa = m.a.index_select(0, rows), xb = m.b.index_select(0, rows);
      m.mean_a[c] = xa.mean(0);
      m.mean_b[c] = xb.mean(0);
      m.sd_a[c] = xa.std(0);
      m.sd_b[c] = xb.std(0);
    }
    return m;
  }();
  return s;
}

// Raw (unnormalised) class centres of docs/design.md#data-sets.
torch::Tensor raw_centres_a() {
  const auto theta = torch::linspace(0.0, 2 * M_PI, 10, torch::kDouble);
  return torch::stack({theta.cos(), theta.sin()}, 1);
}
torch::Tensor raw_centres_b() {
  return torch::tensor({1.0,     .25, 0.0,     .5, 0.0,     1.0, 1.0 / 3, .25, 1.0 / 3, .75,
                        2.0 / 3, .5,  2.0 / 3, .5, 2.0 / 3, .5,  1.0,     .25, 1.0,     .75},
                       torch::kDouble)
      .reshape({10, 2});
}

// Least-squares fit mean = slope · raw + offset for one dimension; returns (slope, max residual).
std::pair<double, double> affine_fit(const torch::Tensor& raw, const torch::Tensor& mean) {
  const auto x = raw - raw.mean(), y = mean - mean.mean();
  const double slope = (x * y).sum().item<double>() / (x * x).sum().item<double>();
  const double resid = (y - slope * x).abs().max().item<double>();
  return {slope, resid};
}

}  // namespace

TEST(Mog, DefaultSplitIs59400TrainAnd600Test) {
  const auto& [train, test] = default_mog();
  EXPECT_EQ(train.size(), 59400);
  EXPECT_EQ(test.size(), 600);
  EXPECT_EQ(train.modalities, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(train.dim("a"), 2);
  EXPECT_EQ(train.dim("b"), 2);
  EXPECT_NO_THROW(train.validate("train"));
  EXPECT_NO_THROW(test.validate("test"));
}

TEST(Mog, EveryDimensionIsMinMaxNormalisedOverTheWholeSet) {
  const auto& s = default_stats();
  for (const auto& x : {s.a, s.b}) {
    for (int64_t d = 0; d < 2; ++d) {
      EXPECT_EQ(x.select(1, d).min().item<double>(), 0.0);
      EXPECT_EQ(x.select(1, d).max().item<double>(), 1.0);
    }
  }
}

TEST(Mog, CoincidingClassesShareTheirMeansOnlyInTheirModality) {
  const auto& s = default_stats();
  auto dist = [](const torch::Tensor& m, int i, int j) { return (m[i] - m[j]).norm().item<double>(); };
  EXPECT_LT(dist(s.mean_a, 0, 9), 0.01);  // θ_0 = 0 and θ_9 = 2π
  EXPECT_GT(dist(s.mean_b, 0, 9), 0.2);
  EXPECT_LT(dist(s.mean_b, 0, 8), 0.01);
  EXPECT_GT(dist(s.mean_a, 0, 8), 0.1);
  for (auto [i, j] : {std::pair{5, 6}, {6, 7}, {5, 7}}) {
    EXPECT_LT(dist(s.mean_b, i, j), 0.01) << i << " " << j;
    EXPECT_GT(dist(s.mean_a, i, j), 0.1) << i << " " << j;
  }
}

TEST(Mog, ClassMeansAreTheSpecCentresUpToThePerDimensionNormalisation) {
  const auto& s = default_stats();
  for (int64_t d = 0; d < 2; ++d) {
    const auto [slope_a, resid_a] = affine_fit(raw_centres_a().select(1, d), s.mean_a.select(1, d));
    const auto [slope_b, resid_b] = affine_fit(raw_centres_b().select(1, d), s.mean_b.select(1, d));
    EXPECT_GT(slope_a, 0.3) << "dim " << d;
    EXPECT_GT(slope_b, 0.5) << "dim " << d;
    EXPECT_LT(resid_a, 0.005) << "dim " << d;
    EXPECT_LT(resid_b, 0.005) << "dim " << d;
  }
}

TEST(Mog, ClassSpreadIsTheNoiseSdScaledByTheNormalisation) {
  const auto& s = default_stats();
  const double noise_a = m2as::data::MogOptions().noise_a(), noise_b = m2as::data::MogOptions().noise_b();
  for (int64_t d = 0; d < 2; ++d) {
    const double slope_a = affine_fit(raw_centres_a().select(1, d), s.mean_a.select(1, d)).first;
    const double slope_b = affine_fit(raw_centres_b().select(1, d), s.mean_b.select(1, d)).first;
    for (int64_t c = 0; c < 10; ++c) {
      EXPECT_NEAR(s.sd_a[c][d].item<double>() / slope_a, noise_a, 0.05 * noise_a) << c << " " << d;
      EXPECT_NEAR(s.sd_b[c][d].item<double>() / slope_b, noise_b, 0.05 * noise_b) << c << " " << d;
    }
  }
}

TEST(Mog, LabelsAreRoughlyUniform) {
  const auto counts = torch::bincount(default_stats().labels, {}, 10);
  ASSERT_EQ(counts.numel(), 10);
  for (int64_t c = 0; c < 10; ++c) {
    EXPECT_GT(counts[c].item<int64_t>(), 5600) << c;  // 6000 ± 5.5 sd
    EXPECT_LT(counts[c].item<int64_t>(), 6400) << c;
  }
}

TEST(Mog, SameSeedIsBitIdenticalOtherSeedDiffers) {
  const auto o = m2as::data::MogOptions().samples(5000).seed(11);
  const auto x = m2as::data::make_mog(o), y = m2as::data::make_mog(o);
  const auto z = m2as::data::make_mog(m2as::data::MogOptions().samples(5000).seed(12));
  for (const auto& m : {"a", "b"}) {
    EXPECT_TRUE(bit_equal(x.first.inputs.at(m), y.first.inputs.at(m))) << m;
    EXPECT_TRUE(bit_equal(x.second.inputs.at(m), y.second.inputs.at(m))) << m;
    EXPECT_FALSE(torch::equal(x.first.inputs.at(m), z.first.inputs.at(m))) << m;
  }
  EXPECT_TRUE(bit_equal(x.first.labels, y.first.labels));
  EXPECT_TRUE(bit_equal(x.second.labels, y.second.labels));
  EXPECT_FALSE(torch::equal(x.first.labels, z.first.labels));
  EXPECT_EQ(x.second.size(), 50);
}

TEST(Mog, BadOptionsNameTheOption) {
  using m2as::data::MogOptions;
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().samples(0)), "'samples'", "got 0");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().noise_a(-1)), "'noise_a'", "got -1");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().noise_b(NAN)), "'noise_b'");
  EXPECT_ERROR_CONTAINS(m2as::data::make_mog(MogOptions().test_fraction(2)), "'test_fraction'");
}

// ---------------------------------------------------------------- mnist-fashion on fake files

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
