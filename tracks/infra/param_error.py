"""ParamError: the error every layer's parameter dataclasses raise (tracks is the lowest
layer); in a module of its own so that the command line can name it without numpy."""

from __future__ import annotations


class ParamError(ValueError):
    """A parameter that breaks its rule, read `name: message`; every layer's parameter
    dataclasses raise it (tracks is the lowest layer), so a config can point at the field.

    `related` names the other fields of a cross-field rule, for the same purpose.
    """

    def __init__(self, name: str, message: str, related: tuple[str, ...] = ()):
        self.name, self.message, self.related = name, message, tuple(related)
        super().__init__(f"{name}: {message}")

    def __reduce__(self) -> tuple[type[ParamError], tuple[str, str, tuple[str, ...]]]:
        return type(self), (self.name, self.message, self.related)
