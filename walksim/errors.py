"""The one exception root of walksim and its kinds."""


class WalksimError(Exception):
    """Root of every error that walksim raises on purpose."""


class ConfigError(WalksimError, ValueError):
    """A parameter is out of its valid range (raised on construction of a parameter object)."""


class ScenarioError(WalksimError):
    """A scenario file cannot be used: its message is one line naming the file, key and valid range.

    The message stays one line whatever the input held: a control character from the file (a key
    named "\n", say) is shown escaped.
    """

    def __init__(self, message: str) -> None:
        super().__init__("".join(c if c.isprintable() else repr(c)[1:-1] for c in str(message)))
