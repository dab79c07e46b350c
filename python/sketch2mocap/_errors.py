"""The errors sketch2mocap raises: the C++ core's InputError and UsageError (core/error.h)."""


class InputError(ValueError):
    """Bad input: a file, a query or a value the engine cannot take.

    ``str(error)`` is the message the command line prints, ``"file:line: message"``
    (``"file: message"`` when no line applies); ``file``, ``line`` (0 when none) and
    ``message`` hold its parts.
    """

    def __init__(self, what, file="", line=0, message=None):
        super().__init__(what)
        self.file = file
        self.line = line
        self.message = what if message is None else message


class UsageError(InputError):
    """A call that is wrong whatever the files hold: a keyword out of its range, keywords
    that cannot go together (what the command line answers with exit status 2)."""


def usage(name, message):
    """A UsageError naming the keyword ``name``, as the C++ side words it."""
    return UsageError(f"{name}: {message}", name, 0, message)
