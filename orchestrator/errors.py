"""The errors simuun reports to its users."""


class SimuunError(Exception):
    """A fault in what the user gave us (a file, a name, a value), told in one line.

    The command line prints ``str(error)`` and exits non-zero, without a traceback.
    """


class SystemDescriptionError(SimuunError):
    """A system description that cannot be run: unknown variable, bad connection..."""


class ArchiveError(SimuunError):
    """An unsafe, malformed or unreadable zip archive or XML document."""


class SSPError(SimuunError):
    """A malformed, unsafe or unreadable SSP/SSD file.

    The SSP readers report the faults of the archive and XML layer underneath them
    (:class:`ArchiveError`) as this error too, with the same message: the caller asked
    for an SSP file.
    """


class SimulationError(SimuunError):
    """A co-simulation that stopped: a component failed, or produced non-finite values.

    ``result`` holds what was computed up to the failure.
    """

    def __init__(self, message: str, result: object = None):
        super().__init__(message)
        self.result = result
