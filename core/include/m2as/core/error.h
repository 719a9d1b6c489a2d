// The one project error type. Every error a user can act on (bad config, missing or corrupt
// file, bad data) is an m2as::Error whose message names the file / key / tensor, what was
// expected and what was found, without the program's name: `m2as` catches it in main, prints
// it after "m2as: " and exits non-zero.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace m2as {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what) : std::runtime_error(what) {}
};

/// The error of a bad setting, in the one shape every reader uses:
/// "`where`: key '`key`': expected `expected`, got `got`".
template <class T>
Error key_error(const std::string& where, const std::string& key, const std::string& expected, const T& got) {
  std::ostringstream msg;
  msg << where << ": key '" << key << "': expected " << expected << ", got " << got;
  return Error(msg.str());
}

}  // namespace m2as
