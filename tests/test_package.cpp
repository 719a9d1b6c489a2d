// The installed CMake package: install this build into a temporary prefix, build the standalone
// consumer project tests/consumer against it (find_package(m2as), m2as::m2as) and run it.
// Slow (it compiles a LibTorch translation unit): set M2AS_SKIP_PACKAGE_TEST=1 to skip it.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace fs = std::filesystem;

namespace {

/// `s` in single quotes for /bin/sh.
std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void append(const fs::path& path, const std::string& text) { std::ofstream(path, std::ios::app) << text; }

/// Runs `command` through the shell with stdout and stderr appended to `output` (after a line
/// `$ command` in `log`, which may be the same file); returns its exit code (-1 if it did not
/// exit normally).
int run(const std::string& command, const fs::path& log, const fs::path& output) {
  append(log, "$ " + command + "\n");
  const int status = std::system((command + " >>" + quote(output.string()) + " 2>&1").c_str());
  const int code = status != -1 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  append(log, "[exit code " + std::to_string(code) + "]\n");
  return code;
}

/// A cache entry `NAME:TYPE=value` of a CMakeCache.txt, or "" if absent.
std::string cache_value(const fs::path& cache, const std::string& name) {
  std::ifstream in(cache);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(name + ":", 0) != 0) continue;
    const auto eq = line.find('=');
    if (eq != std::string::npos) return line.substr(eq + 1);
  }
  return "";
}

fs::path unique_temp_dir() {
  std::random_device rd;
  const auto ticks = std::chrono::steady_clock::now().time_since_epoch().count();
  std::stringstream name;
  name << "m2as_package_" << ::getpid() << "_" << ticks << "_" << std::hex << rd();
  return fs::temp_directory_path() / name.str();
}

}  // namespace

TEST(Package, ConsumerBuildsAgainstInstalledPrefix) {
  if (const char* skip = std::getenv("M2AS_SKIP_PACKAGE_TEST");
      skip != nullptr && *skip != '\0' && std::string(skip) != "0") {
    GTEST_SKIP() << "M2AS_SKIP_PACKAGE_TEST is set";
  }
  const std::string cmake = M2AS_CMAKE_COMMAND;
  const fs::path binary_dir = M2AS_BINARY_DIR;
  const fs::path consumer_src = fs::path(M2AS_SOURCE_DIR) / "tests" / "consumer";
  const fs::path tmp = unique_temp_dir();
  const fs::path prefix = tmp / "prefix";
  const fs::path build = tmp / "build";
  const fs::path log = tmp / "package.log";
  const fs::path consumer_out = tmp / "consumer.out";
  ASSERT_TRUE(fs::create_directories(prefix)) << tmp;

  bool ok = false;
  [&] {
    ASSERT_EQ(run(quote(cmake) + " --install " + quote(binary_dir.string()) + " --prefix " + quote(prefix.string()),
                  log, log),
              0)
        << "install failed";

    // The installed package must not point back into the source or build tree.
    for (const auto& entry : fs::recursive_directory_iterator(prefix / "lib")) {
      if (entry.path().extension() != ".cmake") continue;
      const std::string text = read_file(entry.path());
      EXPECT_EQ(text.find(M2AS_SOURCE_DIR), std::string::npos) << entry.path();
      EXPECT_EQ(text.find(binary_dir.string()), std::string::npos) << entry.path();
    }

    // The consumer uses this build's compiler; it finds m2as (and, through the package, its
    // dependencies) from the prefix only.
    std::string configure = quote(cmake) + " -S " + quote(consumer_src.string()) + " -B " + quote(build.string()) +
                            " -DCMAKE_PREFIX_PATH=" + quote(prefix.string()) + " -DCMAKE_BUILD_TYPE=Release";
    const std::string compiler = cache_value(binary_dir / "CMakeCache.txt", "CMAKE_CXX_COMPILER");
    if (!compiler.empty()) configure += " -DCMAKE_CXX_COMPILER=" + quote(compiler);
    ASSERT_EQ(run(configure, log, log), 0) << "configuring the consumer failed";
    const std::string m2as_dir = cache_value(build / "CMakeCache.txt", "m2as_DIR");
    ASSERT_EQ(m2as_dir.rfind(prefix.string(), 0), 0u) << "m2as was found outside the install prefix: " << m2as_dir;

    ASSERT_EQ(run(quote(cmake) + " --build " + quote(build.string()) + " -j2", log, log), 0)
        << "building the consumer failed";

    const int code = run(quote((build / "m2as_consumer").string()), log, consumer_out);
    const std::string output = read_file(consumer_out);
    append(log, "consumer output:\n" + output);
    EXPECT_EQ(code, 0) << "the consumer failed";
    EXPECT_NE(output.find("a_b"), std::string::npos) << "no subset a_b in the consumer output";
    ok = code == 0 && output.find("a_b") != std::string::npos;

    // The Python module, when this build has it (docs/python.md): importable from the prefix alone, an environment
    // made and reset with it.
    const std::string python = cache_value(binary_dir / "CMakeCache.txt", "Python_EXECUTABLE");
    if (!python.empty() && fs::exists(binary_dir / "python" / "m2as")) {
      fs::path site;
      for (const auto& entry : fs::recursive_directory_iterator(prefix / "lib"))
        if (entry.path().filename() == "m2as" && fs::exists(entry.path() / "__init__.py"))
          site = entry.path().parent_path();
      ASSERT_FALSE(site.empty()) << "no Python package m2as under " << prefix / "lib";
      const fs::path python_out = tmp / "python.out";
      const std::string script =
          "import m2as; assert m2as.__file__.startswith('" + prefix.string() +
          "'), m2as.__file__; e = m2as.PerceivedEnv({}, m2as.M2VAE([('camera', 96), ('lidar', 64), ('proximity', "
          "64)]), num_envs=2); o, _ = e.reset(seed=1); print('python', tuple(o['state'].shape))";
      const int py_code = run("cd " + quote(tmp.string()) + " && PYTHONPATH=" + quote(site.string()) + " " +
                                  quote(python) + " -c " + quote(script),
                              log, python_out);
      const std::string py_output = read_file(python_out);
      append(log, "python output:\n" + py_output);
      EXPECT_EQ(py_code, 0) << "the installed Python module failed";
      EXPECT_NE(py_output.find("python (6, 12)"), std::string::npos) << py_output;
      ok = ok && py_code == 0 && py_output.find("python (6, 12)") != std::string::npos;
    }
  }();

  if (ok && !::testing::Test::HasFailure()) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
  } else {
    ADD_FAILURE() << "log " << log << " (the folder " << tmp << " is kept):\n" << read_file(log);
  }
}
