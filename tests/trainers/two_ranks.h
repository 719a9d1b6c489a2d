// Two ranks of a process group in one test process (two threads, a rendezvous on a free port): what
// the tests of collectives run their bodies on.
#pragma once

#include <future>

#include "m2as/trainers/run/process_group.h"
#include "trainers/process_util.h"

namespace m2as::testing {

// Runs `body(group)` on ranks 0 and 1 of a group joined by two threads of this process.
template <class Body>
void two_ranks(Body body, double timeout = 20) {
  const int port = m2as::testing::free_port();
  auto run = [&](int rank) {
    trainers::LaunchInfo l;
    l.rank = rank, l.world_size = 2, l.master_port = port, l.launcher = "environment";
    auto g = trainers::ProcessGroup::join(trainers::DistributedOptions().timeout_seconds(timeout), l);
    body(g);
  };
  auto r1 = std::async(std::launch::async, run, 1);
  run(0);
  r1.get();
}

}  // namespace m2as::testing
