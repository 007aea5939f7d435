"""Worker pools stopped on an error: the parent never waits for ever on a worker it killed."""

from __future__ import annotations

import subprocess
import sys
import textwrap

SCRIPT = textwrap.dedent("""
    import concurrent.futures as cf, time
    from auvrac.core.processes import kill_pool

    def work(i):
        if i == 0:
            time.sleep(0.3)
            raise OSError(28, "No space left on device")
        return b"x" * 50_000_000                  # far more than a pipe holds: the send is under way

    if __name__ == "__main__":
        pool = cf.ProcessPoolExecutor(2)
        futures = [pool.submit(work, i) for i in range(4)]
        try:
            for f in cf.as_completed(futures):
                f.result()
        except OSError:
            time.sleep(0.05)
            kill_pool(pool)
            print("stopped")
""")


def test_killing_a_pool_whose_worker_is_sending_a_large_result_lets_the_parent_exit(tmp_path):
    script = tmp_path / "pool.py"
    script.write_text(SCRIPT)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "stopped", done.stderr


def test_killing_a_multiprocessing_pool_terminates_it():
    import multiprocessing

    from auvrac.core.processes import kill_pool

    pool = multiprocessing.get_context("spawn").Pool(1)
    worker = pool._pool[0]
    kill_pool(pool)
    worker.join(10)
    assert not worker.is_alive()
