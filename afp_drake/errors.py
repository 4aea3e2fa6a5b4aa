"""The one exception type for bad user input.

Every check of a file, a config field or a value raises `AfpInputError` with a message
that names the file/field/value and says what would be valid; the CLI prints it as one
line on stderr and exits non-zero.
"""


class AfpInputError(ValueError):
    """Bad user input: a file, a configuration field or a value that cannot be used."""
