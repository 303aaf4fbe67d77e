"""``helipad config init`` and ``helipad config show``: the daemon's configuration file.

helipad config init [--out FILE] [--force]    write the commented default TOML (stdout if no --out)
helipad config show [--config FILE]           the effective config, with where each value came from

Precedence: defaults < the TOML file < environment variables ``HELIPAD_<SECTION>_<KEY>``
< command-line flags. ``HELIPAD_CONFIG`` names the file when ``--config`` is not given.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.errors import UsageError
from gcs.output import write_atomically

if TYPE_CHECKING:
    from gcs.config import ServiceConfig

__all__ = [
    "add_config_argument",
    "config_path",
    "effective_config",
    "flag_overrides",
    "register",
]


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` (default ``$HELIPAD_CONFIG``, else none)."""
    parser.add_argument(
        "--config",
        metavar="FILE",
        default=None,
        help="TOML config file (default $HELIPAD_CONFIG; see helipad config init)",
    )


def config_path(arg: str | None, env: Mapping[str, str] | None = None) -> Path | None:
    """The config file from ``--config`` or ``$HELIPAD_CONFIG`` (``None``: defaults only)."""
    env = os.environ if env is None else env
    text = arg if arg is not None else env.get("HELIPAD_CONFIG") or None
    return None if text is None else Path(text).expanduser()


def flag_overrides(args: argparse.Namespace, flags: Mapping[str, str]) -> dict[str, object]:
    """The config overrides given by flags (config key -> flag; None: flag not given)."""
    return {
        key: getattr(args, flag.lstrip("-").replace("-", "_"), None) for key, flag in flags.items()
    }


def effective_config(
    path: Path | None,
    overrides: Mapping[str, object] | None = None,
    flags: Mapping[str, str] | None = None,
) -> ServiceConfig:
    """``load_config`` with ``os.environ``, a bad value turned into a one-line UsageError
    (naming the flag from ``flags``, config key -> flag, when a flag gave it)."""
    from gcs.config import ConfigError, resolve_config

    try:
        return resolve_config(path, os.environ, overrides or {}, flags).config
    except ConfigError as exc:
        raise UsageError(str(exc)) from None


def register(sub: Any) -> None:
    p = sub.add_parser(
        "config",
        help=help_of("config"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    inner = p.add_subparsers(dest="config_command", metavar="ACTION", parser_class=type(p))
    inner.required = True
    init = inner.add_parser("init", help="write the commented default configuration")
    init.add_argument("--out", metavar="FILE", default=None, help="write here (default stdout)")
    init.add_argument("--force", action="store_true", help="replace an existing --out file")
    init.set_defaults(handler=_init)
    show = inner.add_parser("show", help="print the effective configuration as TOML")
    add_config_argument(show)
    show.add_argument("--no-origins", action="store_true", help="leave out where values came from")
    show.set_defaults(handler=_show)


def _init(args: argparse.Namespace) -> int:
    from gcs.config import default_toml

    text = default_toml()
    if args.out is None:
        print(text, end="")
        return 0
    out = Path(args.out).expanduser()
    if out.exists() and not args.force:
        raise UsageError(f"{out} exists; pass --force to replace it or another --out")
    write_atomically(out, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    print(f"wrote {out} (edit it, then: helipad config show --config {out})")
    return 0


def _show(args: argparse.Namespace) -> int:
    from gcs.config import ConfigError, resolve_config, to_toml

    try:
        resolved = resolve_config(config_path(args.config), os.environ, {})
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    origins = None if args.no_origins else resolved.origins
    print(to_toml(resolved.config, origins, comments=False), end="")
    return 0
