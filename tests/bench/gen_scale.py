#!/usr/bin/env python3
"""Benchmark of the back end: `dagc compile` and `g++ -O2` of the output, by model size.

    .venv/bin/python tests/bench/gen_scale.py [NODES ...]    (default: face 1000 10000 100000)

`face` is models/face/face.dag; a number is the grid model of tests/bench/grid_model.py
(a curved grid mesh with a static shape layer, three weighted local layers, a jaw
rotation and a pose). Goals: face-size generation under 2 s; 100,000 nodes generated
under 60 s and compiled under 120 s. The compile runs under a memory cap of 8 GB.
Also runs the compiled code once per size (Evaluate with the Jacobian), for scale.
"""

import os
import resource
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)
from dagc.backend.names import camel_case  # noqa: E402  the struct dagc writes
from grid_model import write_grid_model  # noqa: E402

DAGC = os.path.join(ROOT, ".venv", "bin", "dagc")
CXX = os.environ.get("CXX", "g++")

TIMER = r"""
#include <chrono>
#include <cstdio>
#include <memory>
#include <vector>
#include "MODEL.h"
int main() {
  using M = dag_models::STRUCT;
  std::vector<double> q(M::kDefaultParams, M::kDefaultParams + M::kNumParams);
  std::vector<double> pos(3 * M::kNumNodes), jac(3.0 * M::kNumNodes * M::kNumParams);
  auto prepared_storage = std::make_unique<M::Prepared>();  // large: on the heap
  const M::Prepared& prepared = *prepared_storage;
  M::Prepare(q.data(), prepared_storage.get());
  for (int mode = 0; mode < 3; ++mode) {
    int reps = 0;
    auto t0 = std::chrono::steady_clock::now();
    double elapsed = 0;
    do {
      if (mode == 0) M::Evaluate(q.data(), pos.data(), jac.data());
      if (mode == 1) M::EvaluatePrepared(prepared, q.data(), pos.data(), jac.data());
      if (mode == 2) M::Evaluate(q.data(), pos.data(), nullptr);
      ++reps;
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } while (elapsed < 0.3);
    std::printf("%.6f ", elapsed / reps * 1e3);
  }
  std::printf("\n");
  return pos[0] == 12345.0;
}
"""


def _cap_memory():
    resource.setrlimit(resource.RLIMIT_AS, (8_000_000_000, 8_000_000_000))


def bench(label: str, model_path: str, work: str) -> None:
    out = os.path.join(work, label)
    t = time.perf_counter()
    r = subprocess.run([DAGC, "compile", model_path, "-o", out], capture_output=True, text=True)
    gen = time.perf_counter() - t
    if r.returncode != 0:
        print(f"{label}: dagc compile failed:\n{r.stderr}")
        return
    name = [f for f in os.listdir(out) if f.endswith(".cc")][0][:-3]
    cc = os.path.join(out, name + ".cc")
    size = os.path.getsize(cc) / 1e6
    t = time.perf_counter()
    r = subprocess.run([CXX, "-std=c++17", "-O2", "-c", cc, "-o", cc + ".o"],
                       capture_output=True, text=True, preexec_fn=_cap_memory, timeout=600)
    comp = time.perf_counter() - t
    if r.returncode != 0:
        print(f"{label}: g++ failed:\n{r.stderr[:2000]}")
        return
    main = os.path.join(out, "timer.cc")
    with open(main, "w") as f:
        f.write(TIMER.replace("MODEL", name).replace("STRUCT", camel_case(name)))
    exe = os.path.join(out, "timer")
    subprocess.run([CXX, "-std=c++17", "-O2", "-I", out, main, cc + ".o", "-o", exe], check=True)
    ms = subprocess.run([exe], capture_output=True, text=True).stdout.split()
    print(f"{label:>8} {gen:8.2f} {comp:9.2f} {size:8.1f} {ms[0]:>12} {ms[1]:>12} {ms[2]:>10}",
          flush=True)


def main():
    sizes = sys.argv[1:] or ["face", "1000", "10000", "100000"]
    with tempfile.TemporaryDirectory() as d:
        print(f"{'model':>8} {'dagc_s':>8} {'g++O2_s':>9} {'cc_MB':>8} {'eval_J_ms':>12} "
              f"{'prepared_ms':>12} {'pos_ms':>10}")
        for s in sizes:
            if s == "face":
                bench("face", os.path.join(ROOT, "models", "face", "face.dag"), d)
            else:
                bench(s, write_grid_model(int(s), os.path.join(d, "models")), d)


if __name__ == "__main__":
    main()
