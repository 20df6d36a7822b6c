"""Errors that reach the user: each names the file, key or entity at fault and what was expected."""


class BipedsimError(Exception):
    """Base class of every error bipedsim reports to a user."""


class InputError(BipedsimError):
    """A scenario, model description or command-line value is invalid (CLI exit status 2)."""


class ModelError(InputError):
    """A model folder (MJCF or robot.toml) is inconsistent with what bipedsim needs."""


class SimulationError(BipedsimError):
    """A simulation could not continue (non-finite state, solver failure)."""


class ControllerError(SimulationError):
    """A controller's numerics failed (a singular matrix, a Newton solve that did not converge): the
    engines end the walk as a fall that quotes it (`controllers.base.NUMERICAL_FAILURES`)."""


class FixedPointError(BipedsimError):
    """Newton's method did not find a fixed point of a return map."""


class Fall(BipedsimError):
    """The walker did not reach its next event: it fell or stalled (on either engine). `time` is when, in s."""

    def __init__(self, reason: str, time: float):
        super().__init__(f"{reason} at t = {time:.3f} s")
        self.reason, self.time = reason, time

    def __reduce__(self):  # so that a fall in a worker process reaches the parent as itself
        return Fall, (self.reason, self.time)
