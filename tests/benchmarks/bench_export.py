"""Time of one PREFIX_step of the exported law, its code size and stack use, in double and in float.

    .venv/bin/python tests/benchmarks/bench_export.py

Exports nps-auv2 under remark5 into a temporary folder, builds it with -O2
-fstack-usage (and -Dnps_auv2_remark5 FLOAT for float), and times 100 000 calls
of PREFIX_step from C, five times.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

from auvrac.app.cli import main as cli

TIMER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "nps_auv2_remark5.h"
int main(void) {
    nps_auv2_remark5_params params; nps_auv2_remark5_state state; nps_auv2_remark5_output out;
    nps_auv2_remark5_measurement m = {{0, 0, 7.5, 0.01, -0.02, 0.3}, {0.1, 0, 0.05, 0, 0.01, 0.02}, 0.0};
    nps_auv2_remark5_reference r = {{0, 0, 8, 0, 0, 0.35}, {0}, {0}};
    struct timespec a, b; int k, n = 100000;
    const nps_auv2_remark5_real dt = (nps_auv2_remark5_real)1e-6;
    nps_auv2_remark5_params_default(&params); nps_auv2_remark5_init(&state, &params);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; ++k) nps_auv2_remark5_step(&m, &r, &state, &params, dt, &out);
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.3f\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / n / 1e3);
    return out.tau[0] > 1e300;
}
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / "pkg"
        cli(["export", "nps-auv2", "--law", "remark5", "--out", str(pkg)])
        (pkg / "timer.c").write_text(TIMER)
        sources = ["nps_auv2_remark5.c", "nps_auv2_remark5_casadi.c", "nps_auv2_remark5_params.c"]
        for precision, flags in (("double", []), ("float", ["-DNPS_AUV2_REMARK5_FLOAT"])):
            subprocess.run(["cc", "-O2", "-std=c99", "-fstack-usage", *flags, "-c", *sources], cwd=pkg, check=True)
            subprocess.run(["cc", "-O2", "-std=c99", *flags, "timer.c", *[s.replace(".c", ".o") for s in sources],
                            "-o", "timer", "-lm"], cwd=pkg, check=True)
            times = sorted(float(subprocess.run(["./timer"], cwd=pkg, capture_output=True, text=True).stdout)
                           for _ in range(5))
            size = subprocess.run(["size", *[s.replace(".c", ".o") for s in sources]], cwd=pkg, capture_output=True,
                                  text=True).stdout
            stack = "".join((pkg / s.replace(".c", ".su")).read_text() for s in sources)
            step_stack = [line for line in stack.splitlines() if "_step" in line or "f0" in line]
            print(f"== {precision}: PREFIX_step median {times[2]:.3f} us (of 5 x 100 000 calls)")
            print("code size (size):\n" + size)
            print("stack (-fstack-usage):\n" + "\n".join(step_stack))


if __name__ == "__main__":
    main()
