"""The process a sandboxed submission runs in: its policy served over the openpi websocket
protocol on a free local port, which it prints as ``ready ws://HOST:PORT`` once it listens.

    python -m wallbench.scoring.host RUN_SPEC [--trust-pickles] [--max-connections N]

It is given the spec of its frozen copy and nothing else: no seeds, no salt, no round folder
(:mod:`wallbench.scoring.sandbox` starts it).
"""

from __future__ import annotations

import argparse
import sys


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Serve one sandboxed round submission.")
    parser.add_argument("spec")
    parser.add_argument("--trust-pickles", action="store_true")
    parser.add_argument("--max-connections", type=int, default=4)
    args = parser.parse_args(argv)

    from wallbench.evaluation.policies import instantiate, resolve
    from wallbench.evaluation.websocket import serve

    def ready(server) -> None:
        host, port = server.socket.getsockname()[:2]
        print(f"ready ws://{host}:{port}", flush=True)

    serve(
        resolve(args.spec, trust_pickles=args.trust_pickles),
        lambda: instantiate(args.spec, args.trust_pickles),
        host="127.0.0.1",
        port=0,
        ready=ready,
        max_connections=args.max_connections,
        idle_timeout=3600.0,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
