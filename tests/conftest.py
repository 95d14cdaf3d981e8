"""Every process the tests start (and this one) runs BLAS on one thread, as the launcher's children do
(docs/architecture.md, Scheduling)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
