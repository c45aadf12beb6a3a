"""``python -m cagelearn.studio [--host H] [--port P] [--outputs DIR]``: serve the cage studio."""

from __future__ import annotations

import argparse
import ipaddress
import sys
from pathlib import Path

from cagelearn.studio.config import (
    DEFAULT_MAX_UPLOAD_BYTES,
    DEFAULT_PORT,
    StudioConfig,
    new_run_dir,
)


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine only (127.0.0.0/8, ::1, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="cagelearn-studio", description=(
        "Serve the cage studio: load an object, plan cages, move tools and compare the exact "
        "label with the networks (docs/studio.md)."))
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to bind (default 127.0.0.1; any other warns)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help=f"port (default {DEFAULT_PORT}; 0: any free port)")
    parser.add_argument("--outputs", default="outputs/studio",
                        help="where the run's folder is made (default outputs/studio)")
    parser.add_argument("--data", default="data/pc_band",
                        help="dataset for known cages and the labeller's resolution")
    parser.add_argument("--max-upload-mb", type=float,
                        default=DEFAULT_MAX_UPLOAD_BYTES / 2**20, help="upload size limit")
    parser.add_argument("--no-networks", action="store_true",
                        help="do not load the networks (no p_cage, no heatmap)")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    import socket

    import uvicorn

    from cagelearn.studio.app import create_app

    if not is_loopback(args.host):
        print(f"WARNING: binding {args.host}: the studio is reachable from other machines and "
              "has no authentication; bind 127.0.0.1 unless you mean it", file=sys.stderr)
    sock = socket.socket(socket.AF_INET6 if ":" in args.host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((args.host, args.port))
    port = sock.getsockname()[1]
    config = StudioConfig(new_run_dir(args.outputs), Path(args.data),
                          int(args.max_upload_mb * 2**20), load_networks=not args.no_networks)
    app = create_app(config)
    host = f"[{args.host}]" if ":" in args.host else args.host
    print(f"cage studio: http://{host}:{port}/  (run folder {config.run_dir})", flush=True)
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning"))
    server.run(sockets=[sock])


if __name__ == "__main__":
    main()
