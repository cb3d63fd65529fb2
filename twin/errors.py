"""Errors a user can fix; the CLI prints them as one line and exits 2."""


class UserError(Exception):
    """Bad input (file, field, option): the message names it and says the fix."""


class DivergenceError(RuntimeError):
    """The simulated state became NaN or ran away; the log up to it is kept."""

    def __init__(self, message: str, time: float):
        super().__init__(message)
        self.time = time
        self.log_path = None  # set by the runner once the log is closed
