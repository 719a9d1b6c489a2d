// Tests of data/src/dataset.cpp: the stored form of docs/design.md#data-sets (round trip, validation
// messages, atomic save, Python interop), Dataset's rows and split_dataset.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "data/dataset_util.h"
#include "m2as/core/error.h"
#include "m2as/data/dataset.h"
#include "test_util.h"

namespace fs = std::filesystem;
using m2as::data::Dataset;
using m2as::data::DatasetSchema;
using m2as::testing::bit_equal;
using m2as::testing::error_of;
using m2as::testing::TempDir;

namespace {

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
  ds.labels[5] = m2as::data::kMaxClasses - 1;  // the largest label allowed: past int16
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

TEST(StoredForm, HugeLabelIsRefusedBeforeAnyClassifierLoopsOverIt) {
  // One flipped bit in a stored label of 6 gives 16 777 222: refused, not fit as 16.8 M classes.
  TempDir tmp;
  const std::string path = tmp.file("huge.pt");
  auto d = good_dict();
  d.insert_or_assign("label", torch::tensor({0, 1, 2, 6 | (1 << 24), 1}, torch::kLong));
  save_dict(path, d);
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "'label'", "< 65536", "got 16777222 in row 3");
  d.insert_or_assign("label", torch::tensor({0, 1, 65535, 3, 1}, torch::kLong));  // the largest allowed
  save_dict(path, d);
  EXPECT_EQ(m2as::data::load_dataset(path).labels.max().item<int64_t>(), 65535);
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
  EXPECT_ERROR_CONTAINS(m2as::data::load_dataset(path), path, "no such data set file");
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
  const std::string python = m2as::testing::kPython;
  if (!fs::exists(python)) GTEST_SKIP() << "no " << python;
  TempDir tmp;
  const Dataset ds = small_dataset();
  const std::string ours = tmp.file("ours.pt"), theirs = tmp.file("theirs.pt");
  m2as::data::save_dataset(ds, ours);
  {
    std::ofstream py(tmp.file("check.py"));
    py << m2as::testing::kPythonTorchPrelude
       << "d = torch.load(sys.argv[1])\n"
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
