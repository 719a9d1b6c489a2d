// What build this is: the project version and the git commit it was built from
// (cmake/m2asVersion.cmake writes them at every build). `m2as --version` and every run
// folder's run.json (trainers/run/provenance.h) report them.
#pragma once

namespace m2as {

/// The project version of CMakeLists.txt, e.g. "0.1.0".
const char* version();
/// The short commit hash the binary was built from, with "-dirty" when the checkout had
/// uncommitted changes to tracked files, or "unknown" when built outside a git checkout.
const char* git_commit();

}  // namespace m2as
