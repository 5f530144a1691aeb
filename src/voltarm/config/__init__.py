"""YAML experiments: the typed schema and its loader."""

from voltarm.config.loader import LoadedConfig, load_config
from voltarm.config.schema import ExperimentConfig

__all__ = ["ExperimentConfig", "LoadedConfig", "load_config"]
