// One enum <-> name table per enum (its names in configs, checkpoints and messages). An enum E
// takes part by specialising enum_names<E>() next to its declaration:
//   template <> const EnumNames<Fusion>& enum_names<Fusion>();   // in the header
//   template <> const EnumNames<Fusion>& enum_names<Fusion>() {  // in its .cpp
//     static const EnumNames<Fusion> n{{Fusion::kSubsetEncoders, "m2vae"}, {Fusion::kPoE, "poe"}};
//     return n;
//   }
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "m2as/core/error.h"

namespace m2as {

template <class E>
using EnumNames = std::vector<std::pair<E, const char*>>;

/// The table of E (specialised for every enum that has names).
template <class E>
const EnumNames<E>& enum_names();

/// The name of `value` ("?" for a value outside the table).
template <class E>
std::string enum_name(E value) {
  for (const auto& [v, name] : enum_names<E>())
    if (v == value) return name;
  return "?";
}

/// Every name of E, in the table's order.
template <class E>
std::vector<std::string> enum_choices() {
  std::vector<std::string> out;
  for (const auto& [v, name] : enum_names<E>()) out.emplace_back(name);
  return out;
}

/// The value named `name`; m2as::Error "`where`: expected one of …, got 'name'" otherwise.
template <class E>
E parse_enum(const std::string& name, const std::string& where) {
  for (const auto& [v, n] : enum_names<E>())
    if (name == n) return v;
  std::string expected;
  for (const auto& [v, n] : enum_names<E>()) expected += (expected.empty() ? "" : ", ") + std::string(n);
  throw Error(where + ": expected one of " + expected + ", got '" + name + "'");
}

}  // namespace m2as
