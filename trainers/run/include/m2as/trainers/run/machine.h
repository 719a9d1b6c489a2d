// `m2as doctor`: what the process really runs on (docs/design.md#numerics): LibTorch version, threads, the BLAS
// library actually mapped into the process, and a measured float32 GEMM rate.
#pragma once

#include <string>
#include <utility>

namespace m2as::trainers {

struct DoctorReport {
  std::string torch_version;
  int threads = 0;
  /// Real path of the loaded BLAS shared object (from /proc/self/maps), or "" if none is mapped.
  std::string blas_library;
  /// "openblas-openmp", "openblas-pthread", "reference", or "unknown".
  std::string blas_kind;
  /// Measured float32 GEMM rate (1024x1024x1024) in GFLOP/s.
  double gemm_gflops = 0.0;
  /// True when the BLAS is the slow reference one (or not OpenBLAS-OpenMP).
  bool slow_blas = false;
  /// c10d with Gloo usable (multi-process training), and what was found.
  bool gloo = false;
  std::string gloo_detail;
  /// The rank and world this process would join (from RANK / WORLD_SIZE / … or Slurm's), or why
  /// those variables are wrong.
  std::string launch;
};

/// The BLAS shared object in use and its kind (DoctorReport's blas_library and blas_kind),
/// without the GEMM measurement: what run folders record (trainers/run/provenance.h).
std::pair<std::string, std::string> blas_in_use();
/// The LibTorch version really loaded (DoctorReport::torch_version).
std::string torch_version_in_use();

/// Runs the checks (takes about a second).
DoctorReport run_doctor();
/// Human-readable lines, with a WARNING line when `slow_blas`.
std::string format_doctor(const DoctorReport& report);

}  // namespace m2as::trainers
