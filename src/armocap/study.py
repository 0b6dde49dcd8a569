"""Studies of many trials and subjects: the trial sheet and ``subjects:`` (config/README.md#studies).

:func:`expand_study` runs before :func:`armocap.config.validate_config`, on the raw config: it
reads the trial sheet (``trial_sheet``, one row per trial, columns checked by
``config/trials.schema.yaml``), turns each row into a ``trials.<id>`` entry built on
``trial_defaults`` (and ``side_defaults.<side>``), and resolves every trial's ``subject: <id>``
against ``subjects``: the trial's ``subject`` mapping (height, mass, lengths) and, unless the trial
gives its own, its ``static`` and ``calibration`` entries come from the subject. The expanded
trials are then checked by the config schema like any other; :meth:`Study.locate` turns an error
in a sheet trial into one naming the sheet, the row and the column.

A trial that names a subject and gives no calibration of its own shares the subject's one
calibration (``results/subjects/<subject>/calibration.json``); :func:`subject_calibrations`
checks, on the validated config, that those trials can share it.

A config without ``trial_sheet`` and with every ``subject`` a mapping is left exactly as it was.
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jsonschema

from armocap.config import _describe, _validator_with_defaults, load_yaml
from armocap.errors import ConfigError

__all__ = [
    "SHEET_SCHEMA_PATH",
    "SheetRow",
    "Study",
    "expand_study",
    "read_trial_sheet",
    "subject_calibrations",
]

SHEET_SCHEMA_PATH = Path(__file__).resolve().parents[2] / "config" / "trials.schema.yaml"
"""The trial sheet's columns (beside the config schema, which holds the config's defaults)."""

SUBJECT_KEYS = ("height", "mass", "lengths")
"""The keys of a subject that make a trial's ``subject`` mapping."""

METHOD_ORDER = ("landmarks", "functional", "optimised")
"""Personalisation methods by the geometry the calibration must record (optimised: all three)."""


@dataclass(frozen=True)
class SheetRow:
    """One row of the trial sheet: its line in the file (1: the header) and its non-empty cells."""

    trial: str
    line: int
    cells: Mapping[str, Any]


@dataclass
class Study:
    """What the expansion did: the sheet's rows, the trials' subjects and the shared calibrations.

    Attributes
    ----------
    sheet
        The trial sheet's path as the config gives it (None: no sheet).
    config_file
        The config file(s), for errors.
    rows
        Trial id -> its sheet row (the sheet's trials only).
    subject_of
        Trial -> the subject id it names (trials with ``subject: <id>``).
    shared
        Trial -> subject, for the trials that use the subject's calibration.
    """

    sheet: str | None = None
    config_file: str | None = None
    rows: dict[str, SheetRow] = field(default_factory=dict)
    subject_of: dict[str, str] = field(default_factory=dict)
    shared: dict[str, str] = field(default_factory=dict)

    def locate(self, exc: ConfigError) -> ConfigError:
        """``exc`` (from :func:`validate_config`) naming the sheet, the row and the column where
        the offending trial comes from the sheet; otherwise ``exc`` itself."""
        row = self.rows.get(exc.trial or "")
        if row is None or not exc.field or not exc.field.startswith(f"trials.{row.trial}"):
            return exc
        path = exc.field[len(f"trials.{row.trial}") :].lstrip(".")
        column = _column_of(path, row.cells)
        if column is None:
            origin = (
                f"subjects.{self.subject_of[row.trial]}"
                if row.trial in self.subject_of
                else "trial_defaults or side_defaults"
            )
            return ConfigError(
                f"{exc.message} (trial from sheet '{self.sheet}', row '{row.trial}' at line {row.line}; "
                f"the value comes from {origin})",
                trial=exc.trial,
                file=self.config_file,
                field=exc.field,
            )
        return ConfigError(
            f"{exc.message} (sheet row '{row.trial}' at line {row.line}, column '{column}'; "
            f"config key {exc.field})",
            trial=exc.trial,
            file=self.sheet,
            field=column,
        )


def _column_of(path: str, cells: Mapping[str, Any]) -> str | None:
    """The sheet column that set the config path ``path`` of a trial (None: none did)."""
    parts = path.split(".") if path else []
    if parts[:1] == ["window"]:
        return next((c for c in ("window_start", "window_end") if c in cells), None)
    if parts[:2] == ["static", "file"] and "static" in cells:
        return "static"
    if parts[:1] == ["subject"] and "subject" in cells:
        return "subject"
    best = None
    for column in cells:
        cparts = column.split(".")
        n = min(len(cparts), len(parts))
        if n and cparts[:n] == parts[:n] and (best is None or len(cparts) > len(best.split("."))):
            best = column
    return best


def deep_merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``over`` written over it: mappings merged key by key, anything else replaced."""
    out = copy.deepcopy(dict(base))
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _trial_node(schema: Mapping[str, Any], path: list[str]) -> Mapping[str, Any] | None:
    """The config schema's node of the trial-entry path ``path`` (None: not a key of it)."""
    defs = schema.get("definitions", {})
    node: Any = schema["properties"]["trials"]["additionalProperties"]
    for part in path:
        while isinstance(node, Mapping) and "$ref" in node:
            node = defs[node["$ref"].rsplit("/", 1)[-1]]
        if not isinstance(node, Mapping):
            return None
        props = node.get("properties", {})
        if part in props:
            node = props[part]
        elif isinstance(node.get("additionalProperties"), Mapping):
            node = node["additionalProperties"]
        else:
            return None
    while isinstance(node, Mapping) and "$ref" in node:
        node = defs[node["$ref"].rsplit("/", 1)[-1]]
    return node


def _cell_value(text: str, node: Mapping[str, Any] | None) -> Any:
    """A config-path column's cell: the text itself for a string key, else a YAML scalar or list."""
    types = (node or {}).get("type")
    if types == "string":
        return text
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text  # the config schema names the type it wants


def read_trial_sheet(
    path: str | Path,
    config_schema: Mapping[str, Any],
    sheet_schema_path: str | Path = SHEET_SCHEMA_PATH,
) -> list[SheetRow]:
    """The rows of the trial sheet at ``path``, each cell typed and checked by the sheet schema.

    Raises
    ------
    ConfigError
        Naming the sheet, the row (trial id) and the column: a missing required column, an unknown
        column, an empty required cell, a value of the wrong type, a duplicate trial id.
    """
    import pandas as pd

    path = Path(path)
    schema = load_yaml(sheet_schema_path)
    try:
        table = pd.read_csv(path, sep="\t", dtype=str, keep_default_na=False, comment=None)
    except FileNotFoundError as exc:
        raise ConfigError("the trial sheet does not exist", file=path, field="trial_sheet") from exc
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise ConfigError(f"not a tab-separated table: {exc}", file=path, field="trial_sheet") from exc
    columns = [str(c).strip() for c in table.columns]
    table.columns = columns
    known = dict(schema["properties"])
    trial_keys = list(config_schema["properties"]["trials"]["additionalProperties"]["properties"])
    for required in schema.get("required", []):
        if required not in columns:
            raise ConfigError(
                f"the trial sheet has no column '{required}' (its columns: {', '.join(columns)})",
                file=path,
                field=required,
            )
    seen_columns: set[str] = set()
    for column in columns:
        if column in seen_columns:
            raise ConfigError("the column is given twice", file=path, field=column)
        seen_columns.add(column)
        if column in known:
            continue
        head = column.split(".", 1)[0]
        special = ("window", "subject", "static", "file", "format")
        if head in trial_keys and head not in special and _trial_node(config_schema, column.split(".")):
            continue
        valid = [*known, *(k for k in trial_keys if k not in known and k != "window")]
        close = difflib.get_close_matches(column, valid, n=1, cutoff=0.5)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        raise ConfigError(
            f"unknown column '{column}'{hint}: a column is one of {', '.join(known)} or a config path "
            "inside a trial entry (e.g. cleaning.max_gap)",
            file=path,
            field=column,
        )
    validator = jsonschema.Draft7Validator(schema)
    rows: list[SheetRow] = []
    lines: dict[str, int] = {}
    for i, record in enumerate(table.to_dict(orient="records")):
        line = i + 2  # the header is line 1
        trial = str(record.get("trial", "")).strip()
        name = trial or f"<line {line}>"
        cells: dict[str, Any] = {}
        for column, raw in record.items():
            text = str(raw).strip()
            if not text:
                continue  # an empty cell: not given
            node = known.get(column)
            if node is not None:
                if node.get("type") == "number":
                    try:
                        cells[column] = float(text)
                    except ValueError:
                        raise ConfigError(
                            f"row '{name}' (line {line}): '{text}' is not a number",
                            trial=trial or None,
                            file=path,
                            field=column,
                        ) from None
                else:
                    cells[column] = text
            else:
                cells[column] = _cell_value(text, _trial_node(config_schema, column.split(".")))
        errors = sorted(validator.iter_errors(cells), key=lambda e: str(e.path))
        if errors:
            err = errors[0]
            column = (
                str(err.path[0])
                if err.path
                else (err.message.split("'")[1] if err.validator == "required" else "trial")
            )
            what = "is empty" if err.validator == "required" else err.message
            raise ConfigError(
                f"row '{name}' (line {line}): column '{column}' {what}",
                trial=trial or None,
                file=path,
                field=column,
            )
        if trial in lines:
            raise ConfigError(
                f"trial '{trial}' is in two rows, lines {lines[trial]} and {line}: trial ids are unique",
                trial=trial,
                file=path,
                field="trial",
            )
        lines[trial] = line
        if ("window_start" in cells) != ("window_end" in cells):
            missing = "window_end" if "window_start" in cells else "window_start"
            raise ConfigError(
                f"row '{trial}' (line {line}): window_start and window_end are given together; "
                f"{missing} is empty",
                trial=trial,
                file=path,
                field=missing,
            )
        rows.append(SheetRow(trial=trial, line=line, cells=cells))
    return rows


def _set_path(entry: dict[str, Any], path: list[str], value: Any) -> None:
    node = entry
    for part in path[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = node[part] = {} if child is None or not isinstance(child, Mapping) else dict(child)
        node = child
    node[path[-1]] = value


def _row_entry(row: SheetRow, defaults: Mapping[str, Any], sides: Mapping[str, Any]) -> dict[str, Any]:
    """The trial entry of a sheet row, before its subject is resolved."""
    cells = row.cells
    entry = deep_merge({}, defaults)
    side = cells.get("side")
    if side is not None and side in sides:
        entry = deep_merge(entry, sides[side])
    entry["file"] = cells["file"]
    if "format" in cells:
        entry["format"] = cells["format"]
    if "window_start" in cells:
        entry["window"] = [cells["window_start"], cells["window_end"]]
    if "subject" in cells:
        entry["subject"] = cells["subject"]
    if "static" in cells:
        base = entry.get("static") if isinstance(entry.get("static"), Mapping) else {}
        entry["static"] = {**base, "file": cells["static"]}
    for column, value in cells.items():
        if "." in column or column not in (
            "trial",
            "file",
            "format",
            "window_start",
            "window_end",
            "subject",
            "side",
            "static",
        ):
            _set_path(entry, column.split("."), value)
    return entry


def _own_keys(row: SheetRow | None, entry: Mapping[str, Any]) -> set[str]:
    """The top-level keys a trial gives itself: its YAML entry's, or the sheet row's columns'."""
    if row is None:
        return set(entry)
    keys = {c.split(".", 1)[0] for c in row.cells}
    return keys | ({"window"} if "window_start" in row.cells else set())


def _check_subjects(subjects: Any, schema: Mapping[str, Any], file: str | None) -> None:
    """Every subject checked in full: height and mass required, lengths, static and calibration
    by the trial's own forms of them (an error names ``subjects.<id>.<field>``)."""
    if subjects is None:
        return
    if not isinstance(subjects, Mapping):
        raise ConfigError("subjects must be a mapping of subject id -> entry", file=file, field="subjects")
    trial = schema["properties"]["trials"]["additionalProperties"]["properties"]
    subject = trial["subject"]["properties"]
    node = {
        "type": "object",
        "additionalProperties": False,
        "required": ["height", "mass"],
        "properties": {
            "height": subject["height"],
            "mass": subject["mass"],
            "lengths": subject["lengths"],
            "static": trial["static"],
            "calibration": trial["calibration"],
        },
        "definitions": schema.get("definitions", {}),
    }
    validator = _validator_with_defaults(node)
    for sid, entry in subjects.items():
        errors = sorted(
            validator.iter_errors(copy.deepcopy(entry)),
            key=lambda e: (len(list(e.absolute_path)), str(e.path)),
        )
        if errors:
            err = errors[0]
            err.path.extendleft(reversed(["subjects", str(sid)]))
            if err.validator == "additionalProperties":
                # the keys of a subject, for the closest valid key
                err.path.clear()
                err.path.extend(["subjects", str(sid)])
                extra = sorted(set(err.instance) - set(node["properties"]))
                close = difflib.get_close_matches(extra[0], list(node["properties"]), n=1, cutoff=0.5)
                hint = (
                    f" (did you mean '{close[0]}'?)"
                    if close
                    else f" (valid keys: {', '.join(node['properties'])})"
                )
                raise ConfigError(
                    f"unknown key '{extra[0]}'{hint}", file=file, field=f"subjects.{sid}.{extra[0]}"
                )
            raise _describe(err, schema, file)


def expand_study(
    config: dict[str, Any],
    schema_path: str | Path,
    *,
    file: str | None = None,
    sheet_schema_path: str | Path = SHEET_SCHEMA_PATH,
) -> Study:
    """Expand the trial sheet and the trials' subjects into ``config["trials"]`` (in place).

    Run before :func:`~armocap.config.validate_config`. A config with neither a sheet nor a
    trial naming a subject is left untouched.

    Raises
    ------
    ConfigError
        A sheet error (naming the sheet, row and column), a trial both in ``trials`` and in the
        sheet, a trial naming an unknown subject, a subject that fails its schema.
    """
    study = Study(config_file=file)
    if not isinstance(config, dict):
        return study
    schema = load_yaml(schema_path)
    _check_subjects(config.get("subjects"), schema, file)
    subjects = config.get("subjects") or {}
    trials = config.get("trials")
    if trials is None:
        trials = {}
    if not isinstance(trials, dict):
        return study  # the config schema says what is wrong
    sheet = config.get("trial_sheet")
    defaults = config.get("trial_defaults") or {}
    sides = config.get("side_defaults") or {}
    if not isinstance(defaults, Mapping) or not isinstance(sides, Mapping):
        return study  # the config schema says what is wrong
    if sheet is not None and isinstance(sheet, str):
        study.sheet = sheet
        rows = read_trial_sheet(sheet, schema, sheet_schema_path)
        added: dict[str, Any] = {}
        for row in rows:
            if row.trial in trials:
                raise ConfigError(
                    f"trial '{row.trial}' is given twice: under trials.{row.trial} in the config "
                    f"({file or 'the config'}) and in the trial sheet '{sheet}', row at line {row.line}",
                    trial=row.trial,
                    file=sheet,
                    field="trial",
                )
            side = row.cells.get("side")
            if side is not None and sides and side not in sides:
                raise ConfigError(
                    f"row '{row.trial}' (line {row.line}): side '{side}' has no side_defaults.{side}",
                    trial=row.trial,
                    file=sheet,
                    field="side",
                )
            study.rows[row.trial] = row
            added[row.trial] = _row_entry(row, defaults, sides)
        trials.update(added)
        config["trials"] = trials
    for name in sorted(trials):
        entry = trials[name]
        if not isinstance(entry, dict) or not isinstance(entry.get("subject"), str):
            continue
        sid = entry["subject"]
        row = study.rows.get(name)
        where = dict(trial=name, file=sheet, field="subject") if row else {}
        if sid not in subjects:
            known = sorted(subjects)
            close = difflib.get_close_matches(sid, known, n=1, cutoff=0.5)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            raise ConfigError(
                f"subject '{sid}' is not in subjects{hint}"
                + (f" (subjects: {', '.join(known)})" if known else ": the config has no subjects section")
                + (f"; sheet row at line {row.line}" if row else ""),
                **(where or dict(trial=name, file=file, field=f"trials.{name}.subject")),
            )
        subject = subjects[sid]
        own = _own_keys(row, entry)
        entry["subject"] = {k: copy.deepcopy(subject[k]) for k in SUBJECT_KEYS if k in subject}
        if "static" in subject:
            if "static" not in entry:
                entry["static"] = copy.deepcopy(subject["static"])
            elif isinstance(
                entry["static"], Mapping
            ):  # the row's static file, the subject's format and window
                entry["static"] = {**copy.deepcopy(subject["static"]), **entry["static"]}
        if "calibration" not in own:  # else its own calibration: results/<trial>/calibration.json
            if "calibration" in subject:
                entry["calibration"] = copy.deepcopy(subject["calibration"])
            study.shared[name] = sid
        study.subject_of[name] = sid
    return study


def subject_calibrations(config: Mapping[str, Any], study: Study) -> dict[str, dict[str, Any]]:
    """Subject -> its calibration's trial entry, for the subjects whose trials share one.

    The entry is the subject's first sharing trial's (in sorted order), which lends the marker
    set, the shoulder labels and the cleaning; its static trial is the subject's where the
    subject gives one, and its personalisation method the most demanding of the trials'
    (optimised records every geometry). ``config`` is validated.

    Raises
    ------
    ConfigError
        Two trials of a subject that disagree on what the shared calibration depends on: the
        marker set's names, the shoulder labels, the calibration entry, or (calibration.source
        static) the static trial; naming both trials.
    """
    by_subject: dict[str, list[str]] = {}
    for trial, sid in sorted(study.shared.items()):
        by_subject.setdefault(sid, []).append(trial)
    subjects = config.get("subjects") or {}
    if by_subject and "subjects" in config["trials"]:
        raise ConfigError(
            "a trial named 'subjects' would write into results/subjects/, where the subjects' shared "
            "calibrations go: rename the trial",
            trial="subjects",
            field="trials.subjects",
        )
    out = {}
    for sid, names in by_subject.items():
        first = config["trials"][names[0]]
        entry = {k: v for k, v in copy.deepcopy(first).items() if k not in ("start", "ablation")}
        for other in names[1:]:
            e = config["trials"][other]
            checks = [
                ("the marker set's names", list(first["markers"]), list(e["markers"]), "markers"),
                ("the shoulder labels", _labels(first["shoulder"]), _labels(e["shoulder"]), "shoulder"),
                ("the calibration entry", first["calibration"], e["calibration"], "calibration"),
            ]
            if first["calibration"].get("source") == "static":
                checks.append(("the static trial", first.get("static"), e.get("static"), "static"))
            for what, a, b, key in checks:
                if a != b:
                    raise ConfigError(
                        f"trials '{names[0]}' and '{other}' of subject '{sid}' share its calibration "
                        f"(results/subjects/{sid}/calibration.json) but differ in {what}: {a} against {b}; "
                        f"make them agree, or give trial '{other}' a calibration entry of its own",
                        trial=other,
                        field=f"trials.{other}.{key}",
                    )
        if "static" in (subjects.get(sid) or {}):
            entry["static"] = {**entry.get("static", {}), **copy.deepcopy(subjects[sid]["static"])}
        methods = [config["trials"][n]["personalise"]["method"] for n in names]
        entry["personalise"] = {**entry["personalise"], "method": max(methods, key=METHOD_ORDER.index)}
        out[sid] = {"trial": names[0], "trials": names, "entry": entry}
    return out


def _labels(shoulder: Any) -> list[str]:
    return list(shoulder["labels"] if isinstance(shoulder, Mapping) else shoulder)
