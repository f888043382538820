"""The one exception root of walksim and its kinds."""


class WalksimError(Exception):
    """Root of every error that walksim raises on purpose."""


class ConfigError(WalksimError, ValueError):
    """A parameter is out of its valid range (raised on construction of a parameter object)."""


class ScenarioError(WalksimError):
    """A scenario file cannot be used: its message is one line naming the file, key and valid range."""
