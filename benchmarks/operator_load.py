"""Load on `gvdn operator`: N scripted operators play whole episodes at once through the API.

Starts ``gvdn operator --port 0 --step-delay 0`` as a user would, runs ``--sessions`` concurrent
sessions (threads, the standard-library client of `gvdn.web.client`, each answering with the
narrowing strategy: the simulated operator's reasoning from the plan), then checks the log
against what the clients saw and prints the figures:

    GVDN_DATA_DIR=../shared/data/houses/raw .venv/bin/python benchmarks/operator_load.py --sessions 50

Also prints the rule robot's success rate with that operator (its navigation between dialogs is
a random walk, so this is what the operator's directions alone achieve).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from gvdn.dialog.operator_log import read_log
from gvdn.web.client import OperatorClient, narrowing_operator, play


class TimedClient(OperatorClient):
    """Records every request's latency."""

    latencies: list[float]

    def request(self, method: str, path: str, body: object = None) -> object:
        start = time.perf_counter()
        try:
            return super().request(method, path, body)
        finally:
            self.latencies.append(time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sessions", type=int, default=50)
    p.add_argument("--house", default="house-I")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "log.jsonl"
        cmd = [sys.executable, "-m", "gvdn", "operator", "--port", "0", "--step-delay", "0",
               "--house", args.house, "--log", str(log)]  # fmt: skip
        server = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
        try:
            url = server.stdout.readline().split()[3]  # type: ignore[union-attr]
            client = TimedClient(url)
            client.latencies = []
            strategy = narrowing_operator(client.plan(args.house))
            start = time.perf_counter()
            with ThreadPoolExecutor(args.sessions) as pool:
                views = list(pool.map(lambda i: play(client, args.house, strategy, seed=i,
                                                     operator=f"load-{i}"), range(args.sessions)))  # fmt: skip
            wall = time.perf_counter() - start
        finally:
            server.terminate()
            server.wait(timeout=30)
        lines = read_log(log)
    dialogs = sum(v["dialogs"] for v in views)
    answers = sum(1 for v in views for m in v["messages"] if m["speaker"] == "operator")
    by_id = {v["id"]: v for v in views}
    matching = sum(
        1
        for d in lines
        if d.record["turns"]
        == [m for m in by_id[d.record["episode"]]["messages"] if m["dialog"] == d.record["dialog"]]
    )
    lat = sorted(client.latencies)
    figures = {
        "sessions": args.sessions,
        "house": args.house,
        "episodes_finished": sum(v["status"] == "finished" for v in views),
        "dialogs": dialogs,
        "operator_answers": answers,
        "requests": len(lat),
        "wall_s": round(wall, 3),
        "requests_per_s": round(len(lat) / wall, 1),
        "latency_ms_median": round(1000 * statistics.median(lat), 2),
        "latency_ms_p95": round(1000 * lat[int(0.95 * (len(lat) - 1))], 2),
        "log_lines": len(lines),
        "log_lines_matching_the_clients": matching,
        "rule_robot_success_rate": round(sum(v["outcome"]["success"] for v in views) / len(views), 3),
    }
    print(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main()
