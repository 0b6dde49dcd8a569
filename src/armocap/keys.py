"""Which solve a result is: :class:`SolveKey`, the one place that spells a solve's directory,
its Snakemake wildcards and its label (docs/pipeline.md#result-files).

A key names the variant (``base``: the trial's own grid), the objective, the initial guess, the
measurement rate n and, for one horizon of a windowed trial (docs/method.md#windowed-horizons),
the window.  The solver is recorded beside the answer (``stats.json``'s ``solver``,
``errors.tsv``'s ``solver``), not in the path: the result paths are a contract that a change of
``solver.name`` keeps, and a run holds one solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import PurePosixPath
from typing import Any

BASE = "base"
"""The variant of a trial's own grid (its results at the unchanged paths)."""


@dataclass(frozen=True, order=True)
class SolveKey:
    """One solve of a trial: ``objective``, ``init``, ``rate`` n, ``variant``, ``window``
    (None: the whole horizon, or the stitched windows) and the ``solver`` (None: not recorded)."""

    objective: str
    init: str
    rate: int
    variant: str = BASE
    window: int | None = None
    solver: str | None = None

    @property
    def grid(self) -> tuple[str, str, int]:
        """(objective, init, n): the key within one variant's grid."""
        return (self.objective, self.init, int(self.rate))

    @property
    def label(self) -> str:
        """``<objective>/<init>/n<rate>`` (and ``/w<window>``), as the logs and tables name a solve."""
        return f"{self.objective}/{self.init}/n{self.rate}" + (
            "" if self.window is None else f"/w{self.window}"
        )

    def path(self, trial: str, name: str | None = None, root: str = "results") -> str:
        """The solve's directory under ``root`` (or the file ``name`` in it):
        ``<root>/<trial>[/variants/<variant>]/solves/<objective>/<init>/n<rate>[/windows/w<window>]``."""
        base = f"{root}/{trial}" if self.variant == BASE else f"{root}/{trial}/variants/{self.variant}"
        out = f"{base}/solves/{self.objective}/{self.init}/n{self.rate}"
        if self.window is not None:
            out += f"/windows/w{self.window}"
        return out if name is None else f"{out}/{name}"

    def wildcards(self) -> dict[str, Any]:
        """The rules' wildcards of the solve (``variant`` only off the base, ``window`` only for a window)."""
        out: dict[str, Any] = {"objective": self.objective, "init": self.init, "rate": str(self.rate)}
        if self.variant != BASE:
            out["variant"] = self.variant
        if self.window is not None:
            out["window"] = str(self.window)
        return out

    @classmethod
    def from_wildcards(cls, wildcards: Any) -> SolveKey:
        """The key of a solve job from its wildcards (a Snakemake ``wildcards`` object or a mapping)."""
        get = wildcards.get if isinstance(wildcards, dict) else lambda k, d=None: getattr(wildcards, k, d)
        window = get("window", None)
        return cls(
            objective=str(get("objective")),
            init=str(get("init")),
            rate=int(get("rate")),
            variant=str(get("variant", BASE) or BASE),
            window=None if window is None else int(window),
        )

    @classmethod
    def from_path(cls, path: str | Any) -> SolveKey:
        """The key of a file or directory of :meth:`path`'s form (e.g. ``.../n3/trajectory.tsv``)."""
        parts = list(PurePosixPath(str(path).replace("\\", "/")).parts)
        if "solves" not in parts:
            raise ValueError(f"{path} is not a solve's path (no solves/ in it)")
        i = len(parts) - 1 - parts[::-1].index("solves")
        objective, init, rate = parts[i + 1], parts[i + 2], parts[i + 3]
        if not rate.startswith("n") or not rate[1:].isdigit():
            raise ValueError(f"{path} is not a solve's path (rate {rate!r}, not n<rate>)")
        variant = parts[i - 1] if i >= 2 and parts[i - 2] == "variants" else BASE
        window = None
        if len(parts) > i + 5 and parts[i + 4] == "windows" and parts[i + 5][1:].isdigit():
            window = int(parts[i + 5][1:])
        return cls(objective, init, int(rate[1:]), variant, window)
