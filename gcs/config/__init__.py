"""The daemon's configuration: typed frozen sections, TOML + environment + flags.

See :mod:`gcs.config.sections` (the fields) and :mod:`gcs.config.load` (precedence).
"""

from gcs.config.errors import ConfigError
from gcs.config.load import ENV_PREFIX, ResolvedConfig, load_config, resolve_config
from gcs.config.sections import (
    SECTIONS,
    AutonomySection,
    EnvelopeSection,
    FailsafeSection,
    LinkSection,
    LoggingSection,
    MarkerSection,
    MqttSection,
    PilotSection,
    ServiceConfig,
    VideoSection,
    WebSection,
)
from gcs.config.toml import default_toml, format_value, to_toml

__all__ = [
    "ENV_PREFIX",
    "SECTIONS",
    "AutonomySection",
    "ConfigError",
    "EnvelopeSection",
    "FailsafeSection",
    "LinkSection",
    "LoggingSection",
    "MarkerSection",
    "MqttSection",
    "PilotSection",
    "ResolvedConfig",
    "ServiceConfig",
    "VideoSection",
    "WebSection",
    "default_toml",
    "format_value",
    "load_config",
    "resolve_config",
    "to_toml",
]
