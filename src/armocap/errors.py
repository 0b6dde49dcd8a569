"""The project's own error types.

Every error a user can meet on bad input is an :class:`ArmocapError` whose message names the
trial, the file and the field involved, so that it can be acted on without reading code.
"""

from __future__ import annotations

from os import PathLike


class ArmocapError(Exception):
    """Base error: bad input, bad configuration or a failed pipeline step.

    Parameters
    ----------
    message
        What is wrong and, where possible, what to do about it.
    trial
        The trial's name from the config, if known.
    file
        The file involved, if any.
    field
        The config key, column, marker label or header field involved, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        trial: str | None = None,
        file: str | PathLike[str] | None = None,
        field: str | None = None,
    ) -> None:
        self.message = message
        self.trial = trial
        self.file = None if file is None else str(file)
        self.field = field
        self.noted: tuple[str, ...] = ()  # notes added after the message (with_note)
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = []
        if self.trial is not None:
            where.append(f"trial '{self.trial}'")
        if self.file is not None:
            where.append(f"file '{self.file}'")
        if self.field is not None:
            where.append(f"field '{self.field}'")
        prefix = ", ".join(where)
        return f"{prefix}: {self.message}" if prefix else self.message

    def with_context(
        self,
        *,
        trial: str | None = None,
        file: str | PathLike[str] | None = None,
        field: str | None = None,
    ) -> ArmocapError:
        """Return a copy of this error with missing context filled in (existing context kept)."""
        copy = type(self)(
            self.message,
            trial=self.trial if self.trial is not None else trial,
            file=self.file if self.file is not None else file,
            field=self.field if self.field is not None else field,
        )
        copy.noted = self.noted
        return copy

    def with_note(self, note: str) -> ArmocapError:
        """Return a copy of this error with ``note`` after its message (its context kept)."""
        copy = type(self)(f"{self.message}; {note}", trial=self.trial, file=self.file, field=self.field)
        copy.noted = (*self.noted, note)
        return copy


class DataError(ArmocapError):
    """A recording, truth file or result file is malformed, inconsistent or implausible."""


class ConfigError(ArmocapError):
    """The configuration does not satisfy the schema or is inconsistent with the data."""
