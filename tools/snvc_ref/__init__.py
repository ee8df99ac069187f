"""snvc reference tools: config, PyTorch reference of SNVC V-A, safetensors I/O, fixtures."""
from .config import Config, ConfigError, preset  # noqa: F401
