"""The project's error base class and the command line's exit codes.

Every error a user's input can cause (a mesh, a glTF, a BVH, a skeleton, a pose file, a checkpoint)
derives from :class:`ZptError`, names the file and says the problem in plain words; ``zpt`` turns
it into its exit code without a traceback. ``ZptError`` is a ``ValueError``, so older code that
catches ``ValueError`` keeps working.
"""


class ZptError(ValueError):
    """Bad input: the message names the file and the problem."""

    exit_code = 3


#: ``zpt``'s exit codes, by name.
EXIT_OK, EXIT_USAGE, EXIT_BAD_INPUT, EXIT_NO_MODELS = 0, 2, 3, 4
