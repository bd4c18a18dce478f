"""``wallbench serve-policy``."""

from __future__ import annotations

import typer

from wallbench.cli.common import (
    app,
    console,
    serve_help,
)


@app.command("serve-policy")
def serve_policy_cmd(
    policy: str = typer.Argument(..., help=serve_help()),
    host: str = typer.Option("127.0.0.1", help="Interface to listen on (0.0.0.0: every interface; then set --token)."),
    port: int = typer.Option(8000, help="TCP port (0: any free port, printed at start)."),
    action_dim: int = typer.Option(20, help="Action size told to the policy when a client sends no reset frame."),
    max_connections: int = typer.Option(
        4, help="Connections served at once (each has its own policy); more are refused with HTTP 503."
    ),
    handshake_timeout: float = typer.Option(
        10.0, help="Seconds a client has to complete the websocket opening handshake before it is dropped."
    ),
    idle_timeout: float = typer.Option(
        300.0,
        help="Seconds the server waits for a client's next complete frame; a client silent longer is disconnected.",
    ),
    max_frame_mb: float = typer.Option(
        2.0,
        help="Largest request frame, MiB. Three 224x224x3 uint8 images are 3 x 150,528 B = 441 KiB, state and "
        "framing under 1 KiB: 2 MiB is a 4.6x margin. A larger frame closes its connection with code 1009 "
        "(message too big); other clients are served on.",
    ),
    token: str | None = typer.Option(
        None,
        envvar="WALLBENCH_POLICY_TOKEN",
        help="Shared token clients must send as 'Authorization: Api-Key TOKEN' (or 'Bearer TOKEN'); without it "
        "HTTP 401, a wrong one HTTP 403. Prefer the environment variable: a command-line argument is visible "
        "to other users in ps. Unset: no authentication.",
        show_default=False,
    ),
    allow_origin: list[str] = typer.Option(
        [],
        "--allow-origin",
        help="A browser Origin allowed to connect, e.g. http://localhost:3000 (repeatable). Connections carrying "
        "any other Origin header are refused with HTTP 403; non-browser clients send none.",
        show_default=False,
    ),
    debug: bool = typer.Option(
        False, "--debug", help="Send clients (and print) full tracebacks instead of one-line errors."
    ),
) -> None:
    """Serve a wallbench policy over the openpi websocket protocol (msgpack-numpy; GET /healthz)."""
    from wallbench.errors import ConfigError
    from wallbench.evaluation.policies import instantiate, resolve, serve_refusal
    from wallbench.evaluation.websocket import serve

    refusal = serve_refusal(policy)
    if refusal is not None:
        console.print(refusal, style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(2)

    def ready(server) -> None:
        bound_host, bound_port = server.socket.getsockname()[:2]
        auth = "token required" if token else "no token: anyone who can reach the port can use the policy"
        console.print(
            f"serving {policy} on ws://{bound_host}:{bound_port} (health: http://{bound_host}:{bound_port}/healthz; "
            f"{auth}; at most {max_connections} connections)",
            markup=False,
            soft_wrap=True,
        )
        if not token and bound_host not in ("127.0.0.1", "::1", "localhost"):
            console.print(f"warning: listening on {bound_host} without --token", style="bold yellow")

    try:
        serve(
            resolve(policy),
            lambda: instantiate(policy),
            host=host,
            port=port,
            action_dim=action_dim,
            ready=ready,
            max_connections=max_connections,
            handshake_timeout=handshake_timeout,
            idle_timeout=idle_timeout,
            max_frame_bytes=int(max_frame_mb * (1 << 20)),
            token=token or None,
            allow_origins=allow_origin,
            debug=debug,
        )
    except ConfigError as exc:
        console.print(str(exc), style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(2) from None
    except OSError as exc:
        console.print(f"cannot serve {policy} on {host}:{port}: {exc}", style="bold red", markup=False, soft_wrap=True)
        raise typer.Exit(1) from None
    except KeyboardInterrupt:
        console.print("stopped")
