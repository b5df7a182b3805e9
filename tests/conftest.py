import os

os.environ.setdefault("MPLBACKEND", "Agg")


def outputs_by_thread_count(script: str, counts=("1", "2")) -> list[str]:
    """Standard output of ``python -c script`` run once per BLAS/OpenMP thread count."""
    import subprocess
    import sys

    outputs = []
    for threads in counts:
        env = dict(os.environ)
        for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env[name] = threads
        run = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True
        )
        assert run.returncode == 0, run.stderr
        outputs.append(run.stdout)
    return outputs
