"""A job module that takes ``IMPORT_SECONDS`` to import, once per worker process: a stand-in for a
worker's start-up (spawning Python, importing torch and Warp) on a loaded machine, which must not
count toward a job's timeout.  Its job function is the fault job (``tests.batch.batch_faults``)."""

import time

from tests.batch.batch_faults import fault_job  # noqa: F401  (the job function, by this module's name)

IMPORT_SECONDS = 4.0
TARGET = "tests.batch.slow_start_job:fault_job"

time.sleep(IMPORT_SECONDS)
