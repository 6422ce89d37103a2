"""How a simulated step ends early (internal to the sim backend)."""


class StepFailed(Exception):
    """Ends a step early with a failure text (the backend prefixes the step)."""


class Stopped(Exception):
    """``stop()`` was called while a step ran."""
