"""Other processes' CPU use while a benchmark block runs, and a wait for a quiet machine
(from /proc/stat; used by bench.py around the STREAM probe and each timed worker)."""

import os
import time


def _cpu_counters():
    """(busy, total) CPU seconds of the whole machine so far, from /proc/stat."""
    try:
        with open("/proc/stat") as fh:
            vals = [int(v) for v in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    hz = os.sysconf("SC_CLK_TCK")
    idle = vals[3] + vals[4]
    return (sum(vals) - idle) / hz, sum(vals) / hz


def _own_cpu() -> float:
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


class Contention:
    """CPU time other processes used while a block ran (``foreign_cores``: their average number
    of busy cores), from /proc/stat minus this process and its children."""

    def __enter__(self):
        self.c0, self.own0, self.t0 = _cpu_counters(), _own_cpu(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        wall = time.perf_counter() - self.t0
        c1 = _cpu_counters()
        if self.c0 is None or c1 is None or wall <= 0:
            self.record = {"wall_s": wall}
            return False
        foreign = max(0.0, (c1[0] - self.c0[0]) - (_own_cpu() - self.own0))
        self.record = {"wall_s": wall, "foreign_cpu_s": foreign, "foreign_cores": foreign / wall}
        return False


def wait_quiet(max_wait_s: float, threshold_cores: float = 0.1) -> dict:
    """Wait (at most max_wait_s) until other processes use under threshold_cores for 0.5 s."""
    t0 = time.perf_counter()
    load = None
    while True:
        with Contention() as c:
            time.sleep(0.5)
        load = c.record.get("foreign_cores")
        waited = time.perf_counter() - t0
        if load is None or load < threshold_cores or waited >= max_wait_s:
            return {"waited_s": waited, "foreign_cores": load}
