"""`python -m bench`: every benchmark of the project, fast path and baseline side by side."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from bench import bench_env  # noqa: E402

if __name__ == "__main__":
    bench_env.main()
    try:
        from bench import bench_train
    except ImportError:
        bench_train = None
    if bench_train is not None:
        bench_train.main()
