"""A campaign on a Dask cluster: the scheduler checked before any run, every wait bounded.

- :func:`check_address` refuses what is not a scheduler address (``tcp://host:port``);
- :func:`open_client` asks the address who it is on a connection of its own, with a
  deadline on every step (a silent listener or an HTTP server is refused within the
  timeout, not after Dask's own minutes), then waits for a first worker as long;
- :func:`run_on_cluster` submits the runs in shrinking chunks and, while it waits,
  asks the scheduler every :data:`POLL` seconds how many workers it has: a cluster
  without workers for ``worker_timeout`` seconds, or a scheduler that stopped
  answering, ends the campaign with :class:`~auvrac.core.errors.ClusterError` (exit 2).
  The runs finished until then are written; those in flight are not recorded at all,
  so that ``--resume`` runs them. A chunk whose worker died twice (Dask's retry spent)
  is a row with status LOST, which ``--resume`` also runs again.
"""

from __future__ import annotations

import asyncio
import re
import time
from collections.abc import Callable

from auvrac.core.errors import BadInputError, ClusterError

__all__ = ["check_address", "open_client", "run_on_cluster", "scheduler_identity", "POLL"]

#: Seconds between two questions to the scheduler while no chunk finishes.
POLL = 2.0
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]{0,252}):(\d{1,5})$")


def check_address(address: str) -> str:
    """``address`` if it is a scheduler address, else a :class:`BadInputError`.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` (also ``tls://``, ``ws://``, ``wss://``), as ``dask scheduler`` prints it.
    """
    match = _ADDRESS.match(address)
    if not match or not 0 < int(match.group(3)) < 65536:
        shown = address if len(address) <= 80 else address[:60] + "..."
        raise BadInputError(f"--scheduler {shown!r} is not a Dask scheduler address",
                            "give it as tcp://HOST:PORT (what `dask scheduler` prints), e.g. tcp://10.0.0.5:8786")
    return address


async def _identity(address: str, timeout: float) -> dict:
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    try:
        await asyncio.wait_for(comm.write({"op": "identity", "n_workers": -1, "reply": True}), timeout)
        return await asyncio.wait_for(comm.read(), timeout)
    finally:
        comm.abort()


def scheduler_identity(address: str, timeout: float) -> dict:
    """What the scheduler at ``address`` says it is (its type, its workers), within ``timeout`` s.

    Parameters
    ----------
    address : str
    timeout : float
        s, for the connection and for the answer each.

    Raises
    ------
    ClusterError
        If nothing answers, or what answers is not a Dask scheduler.
    """
    try:
        reply = asyncio.run(_identity(address, timeout))
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"no Dask scheduler answered at {address} within {timeout:g} s ({str(exc) or 'no reply'})",
                           "start one with `dask scheduler` (and workers with `dask worker ADDRESS`), check the "
                           "address, or raise --connect-timeout") from None
    except Exception as exc:                  # a reply that is not Dask's protocol
        raise ClusterError(f"{address} is not a Dask scheduler ({type(exc).__name__})",
                           "give the address `dask scheduler` prints") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        raise ClusterError(f"{address} answered, but not as a Dask scheduler", "give the address `dask scheduler` "
                           "prints (not a worker's or the dashboard's)")
    return reply


def open_client(address: str, timeout: float) -> object:
    """A Dask client on the scheduler at ``address``, with at least one worker, within about 3 ``timeout``.

    Parameters
    ----------
    address : str
    timeout : float
        s: for the scheduler to answer, for the client to connect, for a first worker.

    Returns
    -------
    distributed.Client
    """
    from distributed import Client

    scheduler_identity(check_address(address), timeout)
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise ClusterError(f"cannot connect a client to the Dask scheduler at {address}: {exc}",
                           "check the address and the network, or raise --connect-timeout") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except TimeoutError:
        client.close()
        raise ClusterError(f"the Dask scheduler at {address} has no workers (waited {timeout:g} s)",
                           f"start some with `dask worker {address}`, or raise --connect-timeout") from None
    return client


def _cluster_lost(client, exc: BaseException) -> bool:
    """Whether a chunk failed because the client lost the scheduler (not because its worker died)."""
    from concurrent.futures import CancelledError

    return isinstance(exc, (CancelledError, asyncio.CancelledError)) or client.status != "running" \
        or "scheduler-connection-lost" in str(exc)


def _workers(address: str, timeout: float) -> int:
    return len(scheduler_identity(address, timeout).get("workers", {}))


def _watch(client, address: str, since: float, worker_timeout: float, pending: int) -> float:
    """Ask the scheduler for its workers; returns since when it has had none (now if it has some)."""
    now = time.monotonic()
    try:
        workers = _workers(address, min(worker_timeout, 10.0))
    except ClusterError as exc:
        raise ClusterError(f"lost the Dask scheduler at {address} with {pending} runs not done: {exc.problem}",
                           "the finished runs are kept: restart the cluster and rerun with --resume") from None
    if workers:
        return now
    if now - since > worker_timeout:
        raise ClusterError(f"the Dask cluster at {address} has had no workers for {worker_timeout:g} s, with "
                           f"{pending} runs not done", "the finished runs are kept: start workers (`dask worker "
                           f"{address}`) and rerun with --resume, or raise --worker-timeout")
    return since


def run_on_cluster(chunks: list[list[dict]], client: object, run_chunk: Callable, on_row: Callable[[dict], None],
                   lost_row: Callable[[dict, str], dict], worker_timeout: float = 60.0) -> None:
    """Run ``chunks`` with ``run_chunk`` on the cluster of ``client``; every finished row goes to ``on_row``.

    Parameters
    ----------
    chunks : list of list of dict
        The tasks, in chunks (:func:`~auvrac.runtime.campaign_pool.guided_chunks`).
    client : distributed.Client
    run_chunk : callable
        ``run_chunk(tasks) -> rows`` (what a worker runs).
    on_row : callable
        Called with every finished row.
    lost_row : callable
        ``lost_row(task, message) -> row`` for a task whose worker died twice.
    worker_timeout : float
        s a cluster may have no workers before the campaign stops.
    """
    from distributed import as_completed

    address = client.scheduler.address
    futures = client.map(run_chunk, chunks, pure=False, retries=1,
                         key=[f"auvrac-runs-{c[0]['index']}-{c[-1]['index']}-{id(c)}" for c in chunks])
    index = {f.key: c for f, c in zip(futures, chunks, strict=True)}
    left = {f.key for f in futures}
    finished = as_completed(futures)
    since = asked = time.monotonic()
    while not finished.is_empty():
        if not finished.has_ready():
            time.sleep(0.05)
            if time.monotonic() - asked > POLL:
                asked = time.monotonic()
                since = _watch(client, address, since, worker_timeout, sum(len(index[k]) for k in left))
            continue
        since = time.monotonic()
        for fut in finished.next_batch(block=False):
            left.discard(fut.key)
            _collect(fut, index[fut.key], client, address, on_row, lost_row)


def _collect(fut, chunk: list[dict], client, address: str, on_row: Callable, lost_row: Callable) -> None:
    """The rows of one finished chunk to ``on_row``; a lost scheduler stops the campaign."""
    try:
        rows = fut.result()
    except Exception as exc:
        if _cluster_lost(client, exc):
            raise ClusterError(f"lost the Dask scheduler at {address} ({type(exc).__name__})",
                               "the finished runs are kept: restart the cluster and rerun with --resume") from None
        rows = [lost_row(t, f"lost on the cluster: {exc}") for t in chunk]
    for row in rows:
        on_row(row)
    fut.release()
