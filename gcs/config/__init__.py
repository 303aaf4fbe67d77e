"""The daemon's configuration: typed frozen sections, TOML + environment + flags.

See :mod:`gcs.config.sections` (the fields) and :mod:`gcs.config.load` (precedence).
"""

from gcs.config.errors import ConfigError
from gcs.config.load import ENV_PREFIX, ResolvedConfig, load_config, resolve_config
from gcs.config.sections import (
    SECTIONS,
    AutonomyConfig,
    EnvelopeConfig,
    FailsafeConfig,
    LinkConfig,
    LoggingConfig,
    MarkerConfig,
    MqttConfig,
    PilotConfig,
    ServiceConfig,
    VideoConfig,
)
from gcs.config.toml import default_toml, format_value, to_toml

__all__ = [
    "ENV_PREFIX",
    "SECTIONS",
    "AutonomyConfig",
    "ConfigError",
    "EnvelopeConfig",
    "FailsafeConfig",
    "LinkConfig",
    "LoggingConfig",
    "MarkerConfig",
    "MqttConfig",
    "PilotConfig",
    "ResolvedConfig",
    "ServiceConfig",
    "VideoConfig",
    "default_toml",
    "format_value",
    "load_config",
    "resolve_config",
    "to_toml",
]
