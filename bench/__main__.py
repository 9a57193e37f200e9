"""`python -m bench`: every benchmark of the project, fast path and baseline side by side.
`python -m bench peers`: this package beside EvoTorch and JAX (gymnax) on the same work (the ``peers`` extra).
`python -m bench trainer`: only the whole training generation beside its evaluation alone, three times (also part
of `python -m bench`)."""

import os
import sys

os.environ.setdefault("OMP_NUM_THREADS", "1")

from bench import bench_baseline, bench_env, bench_peers, bench_train  # noqa: E402

if __name__ == "__main__":
    if sys.argv[1:] == ["peers"]:
        bench_peers.main()
    elif sys.argv[1:] == ["trainer"]:
        bench_train.bench_trainer()
    elif sys.argv[1:]:
        sys.exit(f"usage: python -m bench [peers | trainer]  (got {' '.join(sys.argv[1:])!r})")
    else:
        bench_train.main()  # first, so its peak RSS is the training generation's alone
        bench_env.main()
        bench_baseline.main()
