#!/usr/bin/env bash
# The ROS-free numerical tests under each OpenBLAS kernel this CPU can run, and single-threaded
# (docs/testing.md, "Numerical tolerances"). numpy's bundled OpenBLAS (DYNAMIC_ARCH) picks its
# kernel by OPENBLAS_CORETYPE; the name it actually runs is printed (e.g. Zen runs the Haswell
# kernels, Prescott the Katmai ones in numpy's build). A kernel needing instructions this CPU lacks
# (SkylakeX without AVX-512) dies with SIGILL on a probe and is reported as skipped.
#   scripts/test_blas_kernels.sh [extra pytest arguments]
# Python: $LWR_VENV/bin/python, default .venv/bin/python (as scripts/env.sh; no set-up is done here).
set -u
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${LWR_VENV:-$ROOT/.venv}/bin/python"
cd "$ROOT"
FILES="test/test_impedance.py test/test_kinestatic.py test/test_robot.py test/test_force.py test/test_spatial.py
       test/test_hybrid_controller.py test/test_physics.py test/test_trajectory.py test/test_pacing.py
       test/test_throttle.py test/test_impedance_ramp.py"
KERNELS="${LWR_BLAS_KERNELS:-Haswell SkylakeX Zen Sandybridge Nehalem Prescott}"
CORENAME='import ctypes, glob, os, numpy
lib = ctypes.CDLL(glob.glob(os.path.join(os.path.dirname(numpy.__file__), os.pardir, "numpy.libs",
                                         "libscipy_openblas*"))[0])
lib.scipy_openblas_get_corename64_.restype = ctypes.c_char_p
numpy.ones((64, 64)) @ numpy.ones((64, 64))
print(lib.scipy_openblas_get_corename64_().decode(), lib.scipy_openblas_get_num_threads64_())'

failed=0
run() {   # run <label> <env assignments...>
    local label=$1; shift
    local core
    if ! core=$(env "$@" "$PYTHON" -c "$CORENAME" 2>/dev/null); then
        echo "[blas] $label: skipped (the kernel does not run on this CPU)"
        return
    fi
    local start=$SECONDS
    # shellcheck disable=SC2086
    if env "$@" "$PYTHON" -m pytest -q -p no:cacheprovider $FILES "${EXTRA[@]}" > "/tmp/lwr_blas_$label.log" 2>&1; then
        echo "[blas] $label (runs: $core): $(tail -n 1 "/tmp/lwr_blas_$label.log") [$((SECONDS - start)) s]"
    else
        failed=1
        echo "[blas] $label (runs: $core): FAILED, see /tmp/lwr_blas_$label.log"
        grep -E '^(FAILED|ERROR)' "/tmp/lwr_blas_$label.log"
    fi
}
EXTRA=("$@")
for kernel in $KERNELS; do
    run "$kernel" OPENBLAS_CORETYPE="$kernel"
done
run threads1 OPENBLAS_NUM_THREADS=1
exit $failed
