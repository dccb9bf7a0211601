"""One training pool for many jobs (apfcli/learn/pool.py): a sweep, a reproduction, a study.

A caller names its units — a job, a map: the agents whose results it needs — and gives
each agent a key; agents with equal keys are one agent, trained once (Table 7.1's κ = 15 is
also a point of the κ sweep). `Feed` trains every agent in one pool, or with workers = N in
N forked processes (`auto_workers`: one per CPU, at most one per PROCESS_MIN_AGENTS
agents), each a pool over its share of the queue (dealt longest first to the least loaded
share, by the pool's cost estimate), and calls on_unit(unit, {key: result})
in this process the moment a unit's last agent is done, while the pools go on: a sweep's
writers, a study's map files run beside the training, and an interrupt keeps every unit
that was done. With blocks=True the units train block by block in their order
(`in_blocks`), so that they finish progressively, not all near the end. A result does not
depend on the pool it trained in (docs/model.md §10), so how agents are dealt changes only
time.

Worker processes die with this one (PR_SET_PDEATHSIG on Linux, and stop() in a finally):
none is ever left behind, also when this process is killed.
"""
from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Hashable, Iterable, Sequence
from typing import Any

from ..learn.pool import PoolAgent, expected_moves, pool_width, queue_order, train_pool
from ..machine import usable_cpus

# a block holds about this many pool widths of agents: enough that its longest agents,
# which enter first, are done before the block's last short ones (a tail as short as one
# longest-first queue's; measured on setup-1 studies), few enough that units finish early
BLOCK_WIDTHS = 3


class PoolError(RuntimeError):
    """A pool process failed or died; the units it had not finished have no results."""


def die_with_parent(sig: int = signal.SIGKILL) -> None:
    """In a forked worker: get `sig` (default: be killed) when the process that forked it
    ends, however it ends (Linux prctl PR_SET_PDEATHSIG; elsewhere the parent's stop() in a
    finally)."""
    with contextlib.suppress(OSError, AttributeError, TypeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(sig), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    if os.getppid() == 1:  # the parent ended before prctl took effect
        os._exit(1)


# A pool process of fewer agents than this is not worth forking: a lock-step move costs a
# fixed ~0.14 ms of numpy calls however few agents it moves, and each process pays it for
# every move of its longest agent. The Table 7.2 sweep (120 agents) took the same wall time
# in one pool process as in two, with 30% less CPU (15% with its figures drawn)
PROCESS_MIN_AGENTS = 256


def auto_workers(n_agents: int, cpus: int | None = None) -> int:
    """Pool processes when the user leaves it to apf: one per CPU this process may use, but
    at most one per PROCESS_MIN_AGENTS agents (an explicit number is taken as given)."""
    cpus = usable_cpus() if cpus is None else cpus
    return max(1, min(cpus, n_agents // PROCESS_MIN_AGENTS))


def deal(agents: Sequence[PoolAgent], n: int,
         units: dict[Hashable, Sequence[Hashable]] | None = None) -> list[list[PoolAgent]]:
    """The agents in n shares of about equal expected cost, longest first to the share with
    the least so far (the shares keep that order). With `units` (job or map -> agent keys)
    and at least n of them, whole units are dealt: a map's or a job's agents stay in one
    pool, so its world tables and yardstick Q* are built in one process only (dealt agent by
    agent, every process built every map's: ~70% more CPU on a 2-map study). Fewer units
    than shares: agent by agent, so that every process has work."""
    groups: list[list[PoolAgent]] = [[a] for a in agents]
    if units is not None and len(units) >= n:
        by_key = {a.key: a for a in agents}
        seen: set = set()
        groups = []
        for keys in units.values():
            g = [by_key[k] for k in keys if k in by_key and k not in seen]
            seen.update(a.key for a in g)
            if g:
                groups.append(g)
        groups += [[a] for a in agents if a.key not in seen]
    cost = [sum(expected_moves(a) for a in g) for g in groups]
    block = [min(a.block for a in g) for g in groups]
    shares: list[list[PoolAgent]] = [[] for _ in range(max(1, n))]
    load = [0.0] * len(shares)
    for i in sorted(range(len(groups)), key=lambda i: (block[i], -cost[i])):
        j = load.index(min(load))
        shares[j].extend(groups[i])
        load[j] += cost[i]
    return [sorted(s, key=queue_order) for s in shares if s]


def in_blocks(agents: Sequence[PoolAgent], units: dict[Hashable, Sequence[Hashable]],
              width: int) -> list[PoolAgent]:
    """The agents with their blocks: the units in their order, cut into blocks of about
    BLOCK_WIDTHS × `width` agents' expected cost; an agent's block is its first unit's.
    The pool trains block after block (longest first within each), so units finish block
    by block, not all near the end as in one longest-first queue."""
    import dataclasses

    by_key = {a.key: a for a in agents}
    if not by_key:
        return []
    mean = sum(expected_moves(a) for a in by_key.values()) / len(by_key)
    size = BLOCK_WIDTHS * max(1, width) * mean
    block, filled, of = 0, 0.0, {}
    for keys in units.values():
        new = [k for k in keys if k in by_key and k not in of]
        if not new:
            continue
        if filled >= size:
            block, filled = block + 1, 0.0
        for k in new:
            of[k] = block
            filled += expected_moves(by_key[k])
    return [dataclasses.replace(a, block=of.get(a.key, block)) for a in by_key.values()]


def rate_line(moves: float, seconds: float, processes: int = 1) -> str:
    """A pool's end line: its agent-moves, wall seconds and wall ns per agent-move of the
    whole pool (tails, refills and results included), the figure docs/performance.md sets
    beside the trainer's at full width; with several pool processes, per process too."""
    if moves <= 0 or seconds <= 0:
        return f"pool: {moves:,.0f} agent-moves in {seconds:.1f} s"
    ns = seconds / moves * 1e9
    per = f", {ns * processes:.0f} ns per process ({processes} pool processes)" if processes > 1 else ""
    return f"pool: {moves:,.0f} agent-moves in {seconds:.1f} s, {ns:.0f} ns per agent-move{per}"


def fork_available() -> bool:
    """Can worker processes be forked here?"""
    return "fork" in multiprocessing.get_all_start_methods()


class Feed:
    """Every agent of many units in one pool (or N pools in forked processes)."""

    def __init__(self, agents: Iterable[PoolAgent], units: dict[Hashable, Sequence[Hashable]],
                 *, blocks: bool = False):
        self.blocks = blocks  # train the units block by block, in their order (in_blocks)
        self.agents: dict[Hashable, PoolAgent] = {}
        for a in agents:
            self.agents.setdefault(a.key, a)
        self.units = {u: list(dict.fromkeys(keys)) for u, keys in units.items()}
        missing = {k for keys in self.units.values() for k in keys} - set(self.agents)
        if missing:
            raise ValueError(f"units need agents that are not given: {sorted(map(str, missing))[:3]}")
        self.waiting = {u: set(keys) for u, keys in self.units.items()}
        self.needed_by: dict[Hashable, list[Hashable]] = {}
        for u, keys in self.units.items():
            for k in keys:
                self.needed_by.setdefault(k, []).append(u)
        self.results: dict[Hashable, Any] = {}
        self.expected = float(sum(expected_moves(a) for a in self.agents.values()))
        self.moves_trained = 0  # agent-moves of the results handed on (exact, any workers)
        self.t0: float | None = None  # start() .. the end of wait(): the pool's wall seconds
        self.seconds = 0.0
        self.done_units: list[Hashable] = []
        self.procs: list[Any] = []
        self.conns: dict[Any, int] = {}
        self.moves: Any = None  # per process: agent-moves done (shared memory)
        self.moves_here = 0.0
        self.on_unit: Callable[[Hashable, dict], None] = lambda u, r: None
        self.shares: list[list[PoolAgent]] = []
        self.width: int | None = None

    # ------------------------------------------------------------------ state

    @property
    def moves_done(self) -> float:
        """Agent-moves trained so far, over every pool."""
        if self.moves is not None:
            return float(sum(self.moves))
        return self.moves_here

    def pending(self) -> list[Hashable]:
        """The units not done, in their order."""
        return [u for u in self.units if self.waiting.get(u)]

    def _got(self, key: Hashable, result: Any) -> None:
        """An agent is done: every unit that now has all its agents goes to on_unit."""
        if key in self.results or key not in self.needed_by:
            return
        self.results[key] = result
        self.moves_trained += result.moves
        for u in self.needed_by[key]:
            w = self.waiting[u]
            w.discard(key)
            if not w and u not in self.done_units:
                self._finish(u)

    def _finish(self, u: Hashable) -> None:
        self.done_units.append(u)
        got = {k: self.results[k] for k in self.units[u]}
        for k in self.units[u]:  # a result no other unit waits for is let go
            if all(not self.waiting[v] for v in self.needed_by[k]):
                self.results.pop(k, None)
        self.on_unit(u, got)

    # ------------------------------------------------------------------ running

    forks = True  # start() forks (before the caller starts any thread)

    def start(self, *, workers: int = 1, width: int | None = None) -> None:
        """Fork the pool processes now (workers > 1; fork only while this process runs no
        other thread); with one, wait() trains in this process."""
        self.width = width
        self.t0 = time.perf_counter()
        todo = list(self.agents.values())
        if self.blocks and todo:
            n = max(1, workers) if fork_available() else 1
            todo = in_blocks(todo, self.units, n * (width or pool_width(todo)))
        shares = deal(todo, workers, self.units) if workers > 1 and fork_available() else []
        if len(shares) < 2:
            self.shares = [todo] if todo else []
            return
        ctx = multiprocessing.get_context("fork")
        self.moves = ctx.Array("d", len(shares), lock=False)
        self.shares = shares
        for i, share in enumerate(shares):
            r, w = ctx.Pipe(duplex=False)
            p = ctx.Process(target=_pool_process, args=(i, share, w, self.moves, width),
                            daemon=True)
            p.start()
            w.close()
            self.procs.append(p)
            self.conns[r] = i

    def wait(self, on_unit: Callable[[Hashable, dict], None],
             progress: Callable[[float, float], None] | None = None,
             should_stop: Callable[[], bool] | None = None, every_s: float = 0.2) -> None:
        """Train (here, or collect from the pool processes) until every unit is done;
        on_unit(unit, {key: result}) as each is."""
        self.on_unit = on_unit
        for u, keys in self.units.items():
            if not keys and u not in self.done_units:
                self._finish(u)
        if not self.procs:
            if self.shares:
                def moved(done: float, _total: float) -> None:
                    self.moves_here = done
                    if progress is not None:
                        progress(done, self.expected)
                train_pool(self.shares[0], on_result=self._got, width=self.width,
                           progress=moved, should_stop=should_stop)
            self._timed()
            return
        from multiprocessing.connection import wait

        while self.conns:
            for conn in wait(list(self.conns), timeout=every_s):
                i = self.conns[conn]
                try:
                    kind, key, value = conn.recv()
                except (EOFError, OSError):
                    raise PoolError(f"pool process {i + 1} ended without its results "
                                    f"(exit {self.procs[i].exitcode})") from None
                if kind == "result":
                    self._got(key, value)
                elif kind == "done":
                    del self.conns[conn]
                    conn.close()
                else:
                    raise PoolError(f"pool process {i + 1} failed: {value}")
            if should_stop is not None and should_stop():
                raise KeyboardInterrupt
            if progress is not None:
                progress(self.moves_done, self.expected)
        self._timed()
        self.stop()

    def _timed(self) -> None:
        if self.t0 is not None:
            self.seconds = time.perf_counter() - self.t0

    @property
    def processes(self) -> int:
        """Pool processes that trained (1: this one)."""
        return max(1, len(self.shares))

    def rate(self) -> str:
        """The end line of this pool (rate_line)."""
        return rate_line(self.moves_trained, self.seconds, self.processes)

    def stop(self) -> None:
        """End the pool processes (at once, if still training) and reap them."""
        for p in self.procs:
            if p.is_alive():
                with contextlib.suppress(OSError):
                    p.kill()
        for p in self.procs:
            p.join(timeout=10)
        for conn in list(self.conns):
            conn.close()
        self.conns.clear()
        self.procs = []

    def run(self, on_unit: Callable[[Hashable, dict], None], *, workers: int = 1,
            width: int | None = None, progress=None, should_stop=None) -> None:
        """start, then wait; the pool processes are stopped however it ends."""
        try:
            self.start(workers=workers, width=width)
            self.wait(on_unit, progress, should_stop)
        finally:
            self.stop()


def _pool_process(i: int, share: list[PoolAgent], conn, moves, width: int | None) -> None:
    """A forked pool process: train its share, each result sent as it is done. Ctrl-C
    reaches the whole process group: the parent stops the pool, this process ignores it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    die_with_parent()
    t0 = time.perf_counter()
    try:
        def progress(done: float, _total: float) -> None:
            moves[i] = done

        train_pool(share, on_result=lambda k, r: conn.send(("result", k, r)), width=width,
                   progress=progress)
        conn.send(("done", None, time.perf_counter() - t0))
    except BaseException as e:  # noqa: BLE001 — the parent decides what to do about it
        with contextlib.suppress(Exception):
            conn.send(("error", None, f"{type(e).__name__}: {e}"))
    finally:
        with contextlib.suppress(Exception):
            conn.close()
        os._exit(0)


def memory_budget(configs: Sequence[Any], processes: int) -> float | None:
    """Bytes one of `processes` pools may take: the smallest memory limit of the configs
    (limits.memory_gb, apfcli/run/limits.py) shared among the processes; None if none is known."""
    from .limits import limits_of, memory_limit

    found = [memory_limit(limits_of(c))[0] for c in configs]
    known = [b for b in found if b is not None]
    if not known:
        return None
    from .limits import BASE_BYTES

    return max(0.0, min(known) / max(processes, 1) - BASE_BYTES)


# --------------------------------------------------------------------------- remote

POOL_ENV, KEY_ENV = "APF_POOL", "APF_POOL_KEY"  # a reproduction's pool: socket, auth key


def remote_address() -> tuple[str, bytes] | None:
    """The pool this process is to feed (set by a reproduction for its sweeps), or None."""
    addr = os.environ.get(POOL_ENV)
    if not addr:
        return None
    return addr, bytes.fromhex(os.environ.get(KEY_ENV, ""))


class RemoteFeed:
    """Feed's interface, its pool another process's (`serve`): this process sends its
    agents — (key, world key, spec, shared) and each world key's resolved config — and its
    units, and gets each unit's results the moment the pool has them. A key names the
    agent (its world config, settings and spec): equal keys of several processes are
    trained once."""

    forks = False  # start() starts a reader thread: fork anything else before it

    def __init__(self, address: tuple[str, bytes], agents: Sequence[tuple], units: dict,
                 world_configs: dict, name: str = ""):
        self.address, self.authkey = address
        self.agents = list(agents)
        self.units = {u: list(k) for u, k in units.items()}
        self.world_configs, self.name = world_configs, name
        self.expected = 0.0
        self.moves_done = 0.0
        self.done_units: list[Hashable] = []
        self.conn: Any = None
        self.thread: Any = None
        import queue

        self.queue: Any = queue.Queue()

    def pending(self) -> list[Hashable]:
        return [u for u in self.units if u not in self.done_units]

    def start(self, *, workers: int = 1, width: int | None = None) -> None:
        """Connect, send the agents, and read the pool's messages in a thread (so that the
        pool never waits for this process, however long a unit takes to write)."""
        import threading
        from multiprocessing.connection import Client

        self.conn = Client(self.address, family="AF_UNIX", authkey=self.authkey)
        self.conn.send(("register", os.getpid(), self.name, self.agents, self.world_configs,
                        self.units))
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        try:
            while True:
                msg = self.conn.recv()
                self.queue.put(msg)
                if msg[0] in ("done", "error"):
                    return
        except (EOFError, OSError):
            self.queue.put(("lost", None, None))

    def wait(self, on_unit, progress=None, should_stop=None, every_s: float = 0.2) -> None:
        """Hand each unit's results to on_unit as they come, until the pool is done."""
        import queue

        while True:
            try:
                kind, a, b = self.queue.get(timeout=every_s)
            except queue.Empty:
                kind = None
            if kind == "unit":
                self.done_units.append(a)
                on_unit(a, b)
            elif kind == "moves":
                self.moves_done, self.expected = a, b
            elif kind == "done":
                return
            elif kind == "error":
                raise PoolError(f"the shared pool failed: {a}")
            elif kind == "lost":
                raise PoolError("the shared pool went away")
            if should_stop is not None and should_stop():
                self._hand_on_trained(on_unit)
                raise KeyboardInterrupt
            if progress is not None:
                progress(self.moves_done, self.expected)

    def _hand_on_trained(self, on_unit, wait_s: float = 2.0) -> None:
        """Stopped: every unit the pool had sent still goes to on_unit, so that it is
        written (a reproduction stops its pool and closes the socket before it signals its
        sweeps, so the reader thread soon reads the socket's end)."""
        import queue

        if self.thread is not None:
            self.thread.join(timeout=wait_s)
        while True:
            try:
                kind, a, b = self.queue.get_nowait()
            except queue.Empty:
                return
            if kind == "unit" and a not in self.done_units:
                self.done_units.append(a)
                on_unit(a, b)

    def stop(self) -> None:
        if self.conn is not None:
            with contextlib.suppress(OSError):
                self.conn.close()
            self.conn = None


class Listening:
    """A Unix socket RemoteFeeds connect to; `env`: the variables that point a process at it."""

    def __init__(self, path: str):
        from multiprocessing.connection import Listener

        self.path, self.key = str(path), os.urandom(16)
        self.listener = Listener(self.path, family="AF_UNIX", authkey=self.key)
        self.env = {POOL_ENV: self.path, KEY_ENV: self.key.hex()}

    def accept(self):
        return self.listener.accept()

    def wake(self) -> None:
        """Connect once, so that a thread blocked in accept() returns."""
        from multiprocessing.connection import Client

        with contextlib.suppress(OSError, EOFError):
            Client(self.path, family="AF_UNIX", authkey=self.key).close()

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self.listener.close()


def listen(path: str) -> Listening:
    """A socket at `path` for the RemoteFeeds of the processes a reproduction starts."""
    return Listening(path)


def shared_feed(clients: Sequence[tuple]) -> Feed:
    """The one pool of `serve`'s clients, each (conn, name, agents, world configs, units) as
    a RemoteFeed registers it: every client's units, unit (c, u) for its u, in the clients'
    order and then each client's own, queued in blocks (Feed's blocks=True, `in_blocks`), so
    that the units finish block by block — a reproduction's sweeps' jobs first, then each
    study's maps in map order — and an interrupted reproduction keeps every block done."""
    from omegaconf import OmegaConf

    from .training import world_from_config

    worlds: dict[str, Any] = {}
    agents: list[PoolAgent] = []
    units: dict[tuple, list] = {}
    for c, (_conn, _name, descs, configs, cunits) in enumerate(clients):
        for wk, plain in configs.items():
            if wk not in worlds:
                worlds[wk] = world_from_config(OmegaConf.create(plain))
        agents += [PoolAgent(k, worlds[wk], spec, shared) for k, wk, spec, shared in descs]
        units.update({(c, u): keys for u, keys in cunits.items()})
    return Feed(agents, units, blocks=True)


def serve(listener: Listening, procs: Sequence[Any], *, workers: int = 1,
          width: int | None = None, progress=None, on_unit=None,
          should_stop=None) -> dict[str, Any]:
    """One pool for every process of `procs` (Popen) that connects (RemoteFeed): wait until
    each has sent its agents or ended, train them all (equal keys once; in blocks of units,
    `shared_feed`), send each process every unit's results as it is done, then "done".
    on_unit(name, unit) is told each. Returns the pool's figures: agents, units, client
    processes, agent-moves, seconds, pool processes."""
    import threading

    got: dict[int, tuple] = {}
    stop = threading.Event()

    def accept() -> None:
        while not stop.is_set():
            try:
                conn = listener.accept()
                msg = conn.recv()
            except (OSError, EOFError):
                continue
            if msg and msg[0] == "register":
                got[msg[1]] = (conn, *msg[2:])
    t = threading.Thread(target=accept, daemon=True)
    t.start()
    pids = {p.pid for p in procs}
    while any(pid not in got for pid in pids):
        if all(p.poll() is not None for p in procs if p.pid not in got):
            break  # the rest ended without registering (a sweep with bad input)
        if should_stop is not None and should_stop():
            raise KeyboardInterrupt
        time.sleep(0.05)
    stop.set()
    listener.wake()  # the accept() returns and its thread ends
    t.join(timeout=5)
    listener.close()

    # in the order the processes were started (a reproduction: its sweeps, then its studies)
    order = [p.pid for p in procs if p.pid in got] + [pid for pid in got if pid not in pids]
    clients = [got[pid] for pid in order]  # (conn, name, agents, world configs, units)
    feed = shared_feed(clients)
    agents = list(feed.agents.values())
    units = feed.units
    if width is None and agents:  # within the smallest memory limit of the configs (limits)
        configs = [plain for c in clients for plain in c[3].values()]
        width = pool_width(agents, memory_budget(configs, workers))
    stats = {"agents": len(feed.agents), "units": len(units), "processes": len(clients),
             "moves": 0, "expected": feed.expected}
    counted: set = set()
    t0 = time.perf_counter()

    def send(c: int, msg: tuple) -> None:
        with contextlib.suppress(OSError):
            clients[c][0].send(msg)

    def done(u: tuple, results: dict) -> None:
        c, unit = u
        send(c, ("unit", unit, results))
        for k, r in results.items():
            if k not in counted:
                counted.add(k)
                stats["moves"] += r.moves
        if on_unit is not None:
            on_unit(clients[c][1], unit)

    try:
        feed.run(done, workers=workers, width=width, progress=progress,
                 should_stop=should_stop)
    except PoolError as e:
        for c in range(len(clients)):
            send(c, ("error", str(e), None))
        stats["error"] = str(e)
    else:
        for c in range(len(clients)):
            send(c, ("done", None, None))
    finally:
        for conn, *_ in clients:
            with contextlib.suppress(OSError):
                conn.close()
    stats["seconds"] = time.perf_counter() - t0
    stats["pool_processes"] = feed.processes
    return stats


__all__ = ["Feed", "Listening", "PoolError", "RemoteFeed", "auto_workers", "deal", "die_with_parent",
           "fork_available", "in_blocks", "listen", "rate_line", "memory_budget", "remote_address",
           "serve", "shared_feed"]
