"""`python -m bench`: every benchmark of the project, fast path and baseline side by side."""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

from bench import bench_baseline, bench_env, bench_train  # noqa: E402

if __name__ == "__main__":
    bench_train.main()  # first, so its peak RSS is the training generation's alone
    bench_env.main()
    bench_baseline.main()
