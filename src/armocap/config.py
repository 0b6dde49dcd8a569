"""Configuration: validation against ``config/schema.yaml`` and typed settings.

The Snakefile calls :func:`validate_config` once at parse time; rules hand each script only the
settings of its own trial (never the whole config), and the scripts build the frozen dataclasses
below from them.  Every error is a :class:`~armocap.errors.ConfigError` naming the trial and the
field, with the closest valid key for a misspelt one.
"""

from __future__ import annotations

import copy
import difflib
import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
import yaml

from armocap.errors import ConfigError
from armocap.names import JOINT_LANDMARKS, PAPER_MARKER_BODIES

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "config" / "schema.yaml"
"""The config schema of the checkout this package is installed from: the one file with defaults."""

VERTICAL_AXES = {"+x": 0, "-x": 0, "+y": 1, "-y": 1, "+z": 2, "-z": 2}
STANDARD_GRAVITY = 9.81
"""m/s^2, the value the design notes prescribe (rounded standard gravity)."""


_FAST_LOADER = getattr(yaml, "CSafeLoader", None)
"""libyaml's safe loader, None where PyYAML was built without libyaml."""


def load_yaml(path: str | Path) -> Any:
    """Read a YAML file; a syntax error is a ConfigError naming the file.

    Parsed by libyaml where PyYAML has it (six times faster; every Snakemake invocation reads
    the config and the schema), with PyYAML's own safe loader's results; a file libyaml refuses
    is parsed again by the pure-Python loader, so that the error message is always that one's."""
    path = Path(path)
    try:
        text = path.read_text()
        if _FAST_LOADER is not None:
            try:
                return yaml.load(text, Loader=_FAST_LOADER)  # libyaml safe loader
            except yaml.YAMLError:
                pass
        return yaml.safe_load(text)
    except FileNotFoundError as exc:
        raise ConfigError("file not found", file=path) from exc
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {exc}", file=path) from exc


def _validator_with_defaults(schema: Mapping[str, Any]) -> jsonschema.protocols.Validator:
    """A Draft 7 validator that also fills in the schema's defaults (in place)."""
    base = jsonschema.Draft7Validator
    validate_properties = base.VALIDATORS["properties"]
    definitions = schema.get("definitions", {})

    def set_defaults(validator, properties, instance, schema):  # type: ignore[no-untyped-def]
        if isinstance(instance, dict):
            for name, sub in properties.items():
                if "default" in sub and name not in instance:
                    instance[name] = copy.deepcopy(sub["default"])
                elif "$ref" in sub and name not in instance:
                    resolved = definitions.get(sub["$ref"].rsplit("/", 1)[-1], {})
                    if "default" in resolved:
                        instance[name] = copy.deepcopy(resolved["default"])
        yield from validate_properties(validator, properties, instance, schema)

    extended = jsonschema.validators.extend(base, {"properties": set_defaults})
    return extended(schema)


def _default_of(node: Mapping[str, Any], definitions: Mapping[str, Any]) -> Any:
    """The value the validator fills in for an absent key of schema ``node`` (or None if none):
    its ``default``, completed, for an object, by the defaults of its properties."""
    while "$ref" in node:
        node = definitions[node["$ref"].rsplit("/", 1)[-1]]
    if "default" not in node:
        return None
    value = copy.deepcopy(node["default"])
    if isinstance(value, dict):
        for name, sub in node.get("properties", {}).items():
            if name not in value:
                filled = _default_of(sub, definitions)
                if filled is not None or "default" in sub:
                    value[name] = filled
    return value


def schema_defaults(section: str, schema_path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """The defaults of a top-level config ``section`` (``ocp``, ``solver``, ``cleaning``, ...),
    exactly as :func:`validate_config` fills them in for a config that leaves it out."""
    schema = load_yaml(schema_path)
    node = schema["properties"].get(section)
    value = None if node is None else _default_of(node, schema.get("definitions", {}))
    if not isinstance(value, dict):
        raise ConfigError(f"the schema gives no defaults for section '{section}'", file=schema_path)
    return value


def _schema_keys_at(schema: Mapping[str, Any], path: Iterable[Any]) -> list[str]:
    """The valid property names of the schema node that the instance path points into."""
    node: Any = schema
    defs = schema.get("definitions", {})

    def deref(n: Any) -> Any:
        while isinstance(n, Mapping) and "$ref" in n:
            n = defs[n["$ref"].split("/")[-1]]
        return n

    node = deref(node)
    for part in path:
        if not isinstance(node, Mapping):
            return []
        props = node.get("properties", {})
        if isinstance(part, str) and part in props:
            node = deref(props[part])
        elif isinstance(part, int) and "items" in node:
            node = deref(node["items"])
        elif isinstance(node.get("additionalProperties"), Mapping):
            node = deref(node["additionalProperties"])
        else:
            return []
    return list(deref(node).get("properties", {})) if isinstance(node, Mapping) else []


def _describe(error: jsonschema.ValidationError, schema: Mapping[str, Any], file: str | None) -> ConfigError:
    path = list(error.absolute_path)
    trial = path[1] if len(path) >= 2 and path[0] == "trials" and isinstance(path[1], str) else None
    field_name = ".".join(str(p) for p in path) or "<top level>"
    if error.validator == "additionalProperties":
        valid = _schema_keys_at(schema, path)
        extra = sorted(set(error.instance) - set(valid)) if isinstance(error.instance, Mapping) else []
        hints = []
        for key in extra:
            close = difflib.get_close_matches(key, valid, n=1, cutoff=0.5)
            hint = f"unknown key '{key}'"
            hint += f" (did you mean '{close[0]}'?)" if close else f" (valid keys: {', '.join(valid)})"
            hints.append(hint)
        key_field = f"{field_name}.{extra[0]}" if extra and path else (extra[0] if extra else field_name)
        return ConfigError("; ".join(hints) or error.message, trial=trial, file=file, field=key_field)
    if error.validator in ("pattern", "propertyNames") and path == ["trials"]:
        return ConfigError(
            f"trial names may contain only letters, digits, '_' and '-': {error.message}",
            trial=str(error.instance),
            file=file,
            field=field_name,
        )
    if error.validator == "enum":
        close = difflib.get_close_matches(str(error.instance), [str(v) for v in error.validator_value], n=1)
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return ConfigError(
            f"{error.instance!r} is not one of {error.validator_value}{hint}",
            trial=trial,
            file=file,
            field=field_name,
        )
    if error.validator == "uniqueItems" and isinstance(error.instance, list):
        seen: dict[str, int] = {}
        for i, item in enumerate(error.instance):
            key = json.dumps(item, sort_keys=True, default=str)
            if key in seen:
                return ConfigError(
                    f"{item!r} is written twice, as items {seen[key]} and {i} of "
                    f"{error.instance}: each may appear once",
                    trial=trial,
                    file=file,
                    field=field_name,
                )
            seen[key] = i
    if error.validator in ("minItems", "maxItems") and isinstance(error.instance, list):
        n, limit = len(error.instance), error.validator_value
        bound = "at least" if error.validator == "minItems" else "at most"
        shown = ", ".join(map(str, error.instance)) or "none"
        return ConfigError(
            f"{n} item{'s' if n != 1 else ''} ({shown}); {bound} {limit} needed" + _meaning(error, schema),
            trial=trial,
            file=file,
            field=field_name,
        )
    if error.validator in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
        return ConfigError(error.message + _meaning(error, schema), trial=trial, file=file, field=field_name)
    return ConfigError(error.message, trial=trial, file=file, field=field_name)


def _meaning(error: jsonschema.ValidationError, schema: Mapping[str, Any]) -> str:
    """' (<description>)' of the nearest schema node above the failing value that describes it
    (its unit, its meaning), or '': a bound is read with its unit."""
    node: Any = schema
    text = None
    for key in error.absolute_schema_path:
        if isinstance(node, Mapping) and "$ref" in node and key not in node:
            node = schema["definitions"][str(node["$ref"]).rsplit("/", 1)[-1]]
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            break
        if isinstance(node, Mapping) and node.get("description"):
            text = node["description"]
    return f" ({' '.join(str(text).split())})" if text else ""


def _specific(error: jsonschema.ValidationError) -> jsonschema.ValidationError:
    """For a value that matches none of a oneOf's forms, the error of the form it comes closest to
    (a list that is too short, not "not valid under any of the given schemas"), when that form is
    of the value's own type; else the error itself."""
    while error.validator in ("oneOf", "anyOf") and error.context:
        same_type = [e for e in error.context if e.validator != "type" and e.validator != "const"]
        if not same_type:
            return error
        error = jsonschema.exceptions.best_match(same_type)
    return error


def validate_config(
    config: dict[str, Any], schema_path: str | Path, *, file: str | None = None
) -> dict[str, Any]:
    """Validate ``config`` against the schema, fill in defaults (in place) and check consistency.

    Returns the same (now completed) dictionary.  Raises ConfigError on the first problem, with
    the trial, the config file (if given) and the dotted field path.
    """
    schema = load_yaml(schema_path)
    if not isinstance(config, dict):
        raise ConfigError("the configuration must be a mapping", file=file)
    validator = _validator_with_defaults(schema)
    errors = sorted(validator.iter_errors(config), key=lambda e: (len(list(e.absolute_path)), str(e.path)))
    if errors:
        raise _describe(_specific(errors[0]), schema, file)
    for name, trial in config["trials"].items():
        w = trial["window"]
        if isinstance(w, list) and not w[0] < w[1]:  # auto: found in the data (docs/method.md#movement-onset)
            raise ConfigError(
                f"the window must run forward, got start {w[0]} s >= end {w[1]} s",
                trial=name,
                file=file,
                field=f"trials.{name}.window",
            )
        _check_angle_keys(name, trial, file)
        _check_duplicate_labels(name, trial, file)
        turn = (trial.get("task") or {}).get("hand_turn")
        if turn is not None and not turn[0] < turn[1]:
            raise ConfigError(
                f"task.hand_turn [{turn[0]:g}, {turn[1]:g}] is no range: the first number must be the smaller",
                trial=name,
                file=file,
                field=f"trials.{name}.task.hand_turn",
            )
        shoulder = trial["shoulder"]
        if (
            isinstance(shoulder, Mapping)
            and shoulder["centre"] == "sphere_fit"
            and shoulder["frame"] == "cluster"
            and len(shoulder["labels"]) < 3
        ):
            raise ConfigError(
                f"shoulder.centre sphere_fit needs three or more labels of one rigid cluster (the "
                f"cluster's frame is fitted per frame); got {len(shoulder['labels'])}: "
                f"{', '.join(map(str, shoulder['labels']))}",
                trial=name,
                file=file,
                field=f"trials.{name}.shoulder.labels",
            )
        for joint, needed in JOINT_LANDMARKS.items():
            missing = [m for m in needed if m not in trial["markers"]]
            if missing:
                raise ConfigError(
                    f"the marker set cannot define the {joint}: personalisation needs {', '.join(needed)}; "
                    f"missing: {', '.join(missing)}",
                    trial=name,
                    file=file,
                    field=f"trials.{name}.markers",
                )
        seen: dict[tuple[str, str], str] = {}
        for marker, entry in trial["markers"].items():
            spec = MarkerSpec.of(marker, entry)
            where = f"trials.{name}.markers.{marker}"
            if marker in RESERVED_NAMES:
                raise ConfigError(
                    f"'{marker}' cannot name a model marker: the clean table's columns "
                    f"{', '.join(RESERVED_NAMES)} are taken (the clock and the shoulder centre)",
                    trial=name,
                    file=file,
                    field=where,
                )
            if spec.body is None:
                raise ConfigError(
                    f"model marker '{marker}' is not one of the paper's six ({', '.join(PAPER_MARKER_BODIES)}), "
                    f"so it needs its body: write {{label: {spec.label}, body: upper_arm | forearm | hand}}",
                    trial=name,
                    file=file,
                    field=where,
                )
            if spec.source == "static":
                clusters = trial.get("clusters") or {}
                missing = [k for k in ("static",) if k not in trial] + (
                    [] if spec.body in clusters else [f"clusters.{spec.body}"]
                )
                if missing:
                    raise ConfigError(
                        f"model marker '{marker}' is a landmark of the static trial (source static), "
                        f"carried by the {spec.body.replace('_', ' ')}'s cluster: the trial needs "
                        f"{' and '.join(missing)}",
                        trial=name,
                        file=file,
                        field=f"trials.{name}.{missing[0]}",
                    )
            key = (spec.source, spec.label)
            if key in seen:
                raise ConfigError(
                    f"model marker {marker} has the same label as {seen[key]} ('{spec.label}'); "
                    f"every model marker needs its own label",
                    trial=name,
                    file=file,
                    field=where,
                )
            seen[key] = marker
        task = trial["task"]
        if has_wheel(trial):
            marker = task["marker"]
            if (
                marker not in trial["markers"]
                or MarkerSpec.of(marker, trial["markers"][marker]).body != "hand"
            ):
                raise ConfigError(
                    f"task.marker '{marker}' must be a model marker on the hand (the point that holds the rim)",
                    trial=name,
                    file=file,
                    field=f"trials.{name}.task.marker",
                )
            if isinstance(task.get("wheel"), Mapping) and not np.linalg.norm(task["wheel"]["axis"]) > 0:
                raise ConfigError(
                    "task.wheel.axis must not be zero",
                    trial=name,
                    file=file,
                    field=f"trials.{name}.task.wheel.axis",
                )
        _check_calibration(name, trial, file)
        if trial["personalise"]["from"] == "static" and "static" not in trial:
            raise ConfigError(
                "personalise.from static needs a static trial (trials.<trial>.static)",
                trial=name,
                file=file,
                field=f"trials.{name}.personalise.from",
            )
        _check_lever_markers(name, trial, config, file)
    _check_levers(config, file)
    _check_horizon(config, file)
    return config


def _check_horizon(config: Mapping[str, Any], file: str | None) -> None:
    """``ocp.horizon``'s overlap against its max_nodes (docs/method.md#windowed-horizons; the
    schema bounds each alone): every window must keep nodes of its own between two half overlaps."""
    horizon = config["ocp"].get("horizon")
    largest = max(config["grid"]["rates"])
    if horizon is not None and horizon["max_nodes"] < 2 * largest + 2:
        # a window of a split has at least about max_nodes / 2 steps: room for the largest rate
        raise ConfigError(
            f"max_nodes {horizon['max_nodes']} leaves windows shorter than the grid's largest rate "
            f"n = {largest} (grid.rates): at least {2 * largest + 2} nodes",
            file=file,
            field="ocp.horizon.max_nodes",
        )
    if horizon is not None and horizon["overlap"] > horizon["max_nodes"] // 2:
        raise ConfigError(
            f"overlap {horizon['overlap']} nodes is more than half of max_nodes {horizon['max_nodes']} "
            f"(at most {horizon['max_nodes'] // 2}), so that every window keeps nodes of its own",
            file=file,
            field="ocp.horizon.overlap",
        )


def _label_lists(trial: Mapping[str, Any]) -> list[tuple[str, list[str]]]:
    """Every list of labels of a trial's entry, with its field: the shoulder labels, each cluster,
    each calibration segment, the thorax's acromion lists."""
    out: list[tuple[str, list[str]]] = []
    shoulder = trial.get("shoulder")
    if isinstance(shoulder, list):
        out.append(("shoulder", list(shoulder)))
    elif isinstance(shoulder, Mapping):
        out.append(("shoulder.labels", list(shoulder.get("labels") or [])))
    for body, labels in (trial.get("clusters") or {}).items():
        out.append((f"clusters.{body}", list(labels)))
    for body, labels in ((trial.get("calibration") or {}).get("segments") or {}).items():
        if isinstance(labels, list):
            out.append((f"calibration.segments.{body}", list(labels)))
    for side in ("right", "left"):
        labels = (trial.get("thorax") or {}).get(side)
        if isinstance(labels, list):
            out.append((f"thorax.{side}", list(labels)))
    return out


def _check_duplicate_labels(name: str, trial: Mapping[str, Any], file: str | None) -> None:
    """One label written twice in one list (a shoulder's or a cluster's labels: its centroid and its
    rigid fit would count that marker twice) is refused naming both places; two model markers of
    one label are refused by :func:`validate_config` itself."""
    for where, labels in _label_lists(trial):
        seen: dict[str, int] = {}
        for i, label in enumerate(labels):
            if label in seen:
                raise ConfigError(
                    f"label '{label}' is written twice in {where}, as items {seen[label]} and {i}: "
                    "each marker counts once (a repeated label would weigh it twice in the centroid "
                    "and the rigid fit)",
                    trial=name,
                    file=file,
                    field=f"trials.{name}.{where}[{i}]",
                )
            seen[label] = i


THORAX_FORMS = (("IJ", "C7", "PX", "T8"), ("right", "left"))
"""The two forms of trials.<trial>.thorax: ISB's landmarks, or the acromions (and a sternum)."""

REFERENCE_TIME_FORMS = ({"offset"}, {"onset"}, {"onset", "threshold"}, {"match", "marker"})
"""The object forms of trials.<trial>.reference.time."""


def _check_angle_keys(name: str, trial: Mapping[str, Any], file: str | None) -> None:
    """The combinations the schema cannot say: a thorax of one form, a reference time of one."""
    thorax = trial.get("thorax")
    if thorax is not None:
        keys = set(thorax)
        isb, acromions = set(THORAX_FORMS[0]), set(THORAX_FORMS[1])
        if not (keys == isb or acromions <= keys <= acromions | {"sternum"}):
            raise ConfigError(
                f"the thorax is ISB's four landmarks {{IJ, C7, PX, T8}} or the acromions {{right, left}} "
                f"with an optional sternum, got {{{', '.join(sorted(keys))}}}",
                trial=name,
                file=file,
                field=f"trials.{name}.thorax",
            )
    reference = trial.get("reference")
    if reference is not None and isinstance(reference.get("time"), Mapping):
        keys = set(reference["time"])
        if keys not in REFERENCE_TIME_FORMS:
            raise ConfigError(
                "reference.time is a column's name, {offset: s}, {onset: label, threshold: f} or "
                f"{{match: column, marker: label}}, got {{{', '.join(sorted(keys))}}}",
                trial=name,
                file=file,
                field=f"trials.{name}.reference.time",
            )
        if keys == {"offset"} and reference.get("rate") is None:
            raise ConfigError(
                "reference.time {offset: s} needs the file's rate (reference.rate, Hz)",
                trial=name,
                file=file,
                field=f"trials.{name}.reference.rate",
            )
    if reference is not None and reference.get("zero") == "static":
        shoulder = trial.get("shoulder")
        moving = isinstance(shoulder, Mapping) and shoulder.get("mode") == "moving"
        centre = shoulder.get("centre") if isinstance(shoulder, Mapping) else "centroid"
        why = (
            "a static trial (trials.<trial>.static)"
            if "static" not in trial
            else None
            if moving and centre in ("calibrated", "centroid")
            else "a moving shoulder at the calibrated centre or the labels' centroid, which the static "
            f"posture places as the motion does (the trial's: {'moving' if moving else 'fixed'}, centre {centre})"
        )
        if why:
            raise ConfigError(
                f"reference.zero static (the model posed in the static trial) needs {why}",
                trial=name,
                file=file,
                field=f"trials.{name}.reference.zero",
            )


def _check_calibration(name: str, trial: Mapping[str, Any], file: str | None) -> None:
    """The calibration's source exists, and the points of measured lengths are points the trial
    has (docs/method.md#calibration)."""
    cal = trial["calibration"]
    where = f"trials.{name}.calibration"
    shoulder = trial["shoulder"]
    moving = isinstance(shoulder, Mapping) and shoulder["mode"] == "moving"
    calibrated = isinstance(shoulder, Mapping) and shoulder["centre"] == "calibrated"
    method = trial["personalise"]["method"]
    if moving and method != "landmarks" and not calibrated:
        raise ConfigError(
            f"personalise.method {method} with a moving shoulder needs shoulder.centre calibrated, so that "
            "the shoulder the model follows is the calibrated centre (docs/method.md#calibration)",
            trial=name,
            file=file,
            field=f"trials.{name}.shoulder.centre",
        )
    source = cal.get("source")
    if source == "calibration" and "file" not in cal:
        raise ConfigError(
            "calibration.source calibration needs calibration.file (the calibration recording)",
            trial=name,
            file=file,
            field=f"{where}.file",
        )
    if source == "static" and "static" not in trial:
        raise ConfigError(
            "calibration.source static needs a static trial (trials.<trial>.static)",
            trial=name,
            file=file,
            field=f"{where}.source",
        )
    if source in ("static", "motion") and "file" in cal:
        raise ConfigError(
            f"calibration.file is a recording of its own, but calibration.source is {source}: "
            "remove the file or the source",
            trial=name,
            file=file,
            field=f"{where}.source",
        )
    window = cal.get("window")
    if window is not None and not window[0] < window[1]:
        raise ConfigError(
            f"the window must run forward, got start {window[0]} s >= end {window[1]} s",
            trial=name,
            file=file,
            field=f"{where}.window",
        )
    labels = {
        MarkerSpec.of(m, e).label: m
        for m, e in trial["markers"].items()
        if MarkerSpec.of(m, e).source == "motion"
    }
    for body, technical in (cal.get("segments") or {}).items():
        for label in technical:
            if label in labels:
                raise ConfigError(
                    f"'{label}' is already the model marker {labels[label]}: a body's model markers join its pose "
                    "by themselves; list only further markers here",
                    trial=name,
                    file=file,
                    field=f"{where}.segments.{body}",
                )
    points = {"shoulder", "elbow", "wrist", "acromion", *trial["markers"]}
    for segment, entry in (trial["subject"].get("lengths") or {}).items():
        if not isinstance(entry, Mapping):
            continue
        for key in ("from", "to"):
            if key in entry and entry[key] not in points:
                raise ConfigError(
                    f"'{entry[key]}' is not a point of this trial: a measured length runs between "
                    f"joint centres (shoulder, elbow, wrist), acromion (the shoulder labels' centroid) "
                    f"or model markers ({', '.join(trial['markers'])})",
                    trial=name,
                    file=file,
                    field=f"trials.{name}.subject.lengths.{segment}.{key}",
                )


def _check_levers(config: Mapping[str, Any], file: str | None) -> None:
    """The ablation solves a subset of the grid's problems (its base solves are the paper's), and
    a marker set named ``all`` is all of the markers; no two sets of one section are the same."""
    grid = config["grid"]
    ablation = grid.get("ablation")
    if ablation:
        for key in ("objectives", "inits"):
            extra = [v for v in ablation[key] if v not in grid[key]]
            if extra:
                raise ConfigError(
                    f"grid.ablation.{key} {extra} are not in grid.{key} {grid[key]}: the ablation "
                    "compares its variants with the grid's own solves of the same problem",
                    file=file,
                    field=f"grid.ablation.{key}",
                )
    for where, sets in (
        ("grid.marker_sets", grid.get("marker_sets")),
        ("grid.ablation.marker_sets", (ablation or {}).get("marker_sets")),
    ):
        seen: dict[frozenset[str], str] = {}
        for set_name, markers in (sets or {}).items():
            if set_name == "all" and markers != "all":
                raise ConfigError(
                    "the marker set name 'all' means all of a trial's markers: write all: all, or name "
                    "the subset otherwise",
                    file=file,
                    field=f"{where}.all",
                )
            key = frozenset(["all"] if markers == "all" else markers)
            if key in seen:
                raise ConfigError(
                    f"marker sets {seen[key]} and {set_name} hold the same markers",
                    file=file,
                    field=f"{where}.{set_name}",
                )
            seen[key] = set_name


def has_wheel(trial: Mapping[str, Any]) -> bool:
    """Whether a validated trial entry has a wheel to hold: ``task.contact`` wheel, or a
    ``task.wheel`` (configured, or ``fit``).  Only such trials get the contact lever."""
    task = trial["task"]
    return task["contact"] == "wheel" or "wheel" in task


def _check_lever_markers(
    name: str, trial: Mapping[str, Any], config: Mapping[str, Any], file: str | None
) -> None:
    """The markers that ``ocp.weights`` and ``grid.marker_sets`` name are the trial's model
    markers (the ablation's marker sets may name others: a set that a trial lacks is skipped)."""
    weights = config["ocp"]["weights"]
    named: list[tuple[str, str]] = []
    if isinstance(weights, Mapping):
        named += [(m, f"ocp.weights.{m}") for m in weights]
    for set_name, markers in (config["grid"].get("marker_sets") or {}).items():
        if markers != "all":
            named += [(m, f"grid.marker_sets.{set_name}") for m in markers]
    for marker, field in named:
        if marker not in trial["markers"]:
            raise ConfigError(
                f"'{marker}' is not a model marker of this trial (its markers: "
                f"{', '.join(trial['markers'])})",
                trial=name,
                file=file,
                field=field,
            )


def benchmark_section(
    section: Any, schema_path: str | Path, *, file: str | None = None
) -> dict[str, Any] | None:
    """The config's ``benchmark`` section validated, its defaults filled in (None: no benchmark).

    Validated on its own, before the trials it expands into are (docs/benchmarks.md#the-benchmark-set);
    an error names ``benchmark.<field>``.
    """
    if section is None:
        return None
    schema = load_yaml(schema_path)
    node = {**schema["properties"]["benchmark"], "definitions": schema.get("definitions", {})}
    section = copy.deepcopy(section)
    errors = sorted(
        _validator_with_defaults(node).iter_errors(section),
        key=lambda e: (len(list(e.absolute_path)), str(e.path)),
    )
    if errors:
        err = errors[0]
        err.path.appendleft("benchmark")  # the field's full path in the config (absolute_path follows)
        raise _describe(err, schema, file)
    return section


def default_calibration(schema_path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """A trial's ``calibration`` entry as the schema fills it in when the trial names none: a
    validated entry equal to it configures no calibration."""
    schema = load_yaml(schema_path)
    node = schema["properties"]["trials"]["additionalProperties"]["properties"]["calibration"]
    value = _default_of(node, schema.get("definitions", {}))
    return dict(value or {})


def load_config(path: str | Path, schema_path: str | Path = SCHEMA_PATH) -> dict[str, Any]:
    """Read a config file and validate it: every default of the schema filled in (its trial sheet
    and subjects expanded into trials first, :mod:`armocap.study`)."""
    from armocap.study import expand_study

    config = load_yaml(path)
    study = expand_study(config, schema_path, file=str(path))
    try:
        return validate_config(config, schema_path, file=str(path))
    except ConfigError as exc:
        raise study.locate(exc) from None


@dataclass(frozen=True)
class LowpassSettings:
    """Zero-lag Butterworth low-pass filter (off by default: the paper used raw positions)."""

    enabled: bool
    cutoff_hz: float
    order: int


@dataclass(frozen=True)
class OutlierSettings:
    """Outliers in time (:mod:`armocap.preprocess.outliers`): a sample beyond the series' bound
    ``max(min_acceleration, factor * q95(|a|))`` (m/s^2) is removed as a gap, a run of more than
    ``max_run`` removals is a step and given back, no step may be faster than ``max_speed`` (m/s)."""

    enabled: bool
    factor: float
    min_acceleration: float
    max_run: int
    max_speed: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OutlierSettings:
        return cls(
            enabled=bool(d["enabled"]),
            factor=float(d["factor"]),
            min_acceleration=float(d["min_acceleration"]),
            max_run=int(d["max_run"]),
            max_speed=float(d["max_speed"]),
        )


@dataclass(frozen=True)
class CleaningSettings:
    """How gaps are handled and whether positions are filtered.

    Attributes
    ----------
    gap_fill
        ``linear``, ``cubic`` or ``none`` (gaps left open, NaN, for the solver to skip).
    max_gap
        Longest fillable gap (s); a longer gap inside the window is an error.
    swap_jump
        Largest change of the distance between two markers on one segment from one sample to
        the next, as a fraction of the shorter of the two distances (scale-free, so a wrong
        length unit is left to personalisation to name); a larger jump inside the window is
        reported as a marker swap. None turns the swap check off.
    swap_turn
        Largest turn (degrees) of the direction between two markers on one segment from one
        sample to the next; a larger turn (two labels exchanged on one segment reverse it) is
        reported as a marker swap.
    cluster_max_residual
        Largest RMS residual (m) of a technical cluster's rigid fit in a frame; beyond it the
        landmarks the cluster carries are missing in that frame (a gap).
    lowpass
        Optional zero-lag low-pass filter.
    outliers
        The check for outliers in time.
    """

    gap_fill: str
    max_gap: float
    swap_jump: float | None
    swap_turn: float
    cluster_max_residual: float
    lowpass: LowpassSettings
    outliers: OutlierSettings

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> CleaningSettings:
        """From the validated ``cleaning`` section (every key present: the schema fills defaults)."""
        lp = d["lowpass"]
        return cls(
            gap_fill=str(d["gap_fill"]),
            max_gap=float(d["max_gap"]),
            swap_jump=None if d["swap_jump"] is None else float(d["swap_jump"]),
            swap_turn=float(d["swap_turn"]),
            cluster_max_residual=float(d["cluster_max_residual"]),
            lowpass=LowpassSettings(
                enabled=bool(lp["enabled"]), cutoff_hz=float(lp["cutoff_hz"]), order=int(lp["order"])
            ),
            outliers=OutlierSettings.from_dict(d["outliers"]),
        )

    @classmethod
    def default(cls, **changes: Any) -> CleaningSettings:
        """The schema's defaults, with ``changes`` (for tests, benchmarks and notebooks)."""
        return replace(cls.from_dict(schema_defaults("cleaning")), **changes)


RESERVED_NAMES: tuple[str, ...] = ("t", "shoulder")
"""Names no model marker may have: the clean table's ``t`` and ``shoulder_x..z`` columns."""


@dataclass(frozen=True)
class MarkerSpec:
    """One model marker of a trial's marker set (``trials.<trial>.markers.<name>``).

    Attributes
    ----------
    label
        The label in the motion file (``source`` motion) or in the static trial (``static``).
    body
        ``upper_arm``, ``forearm`` or ``hand``; None where a name outside the paper's six gives
        none (an error of the config).
    source
        ``motion`` (tracked in the motion file) or ``static`` (a landmark of the static trial
        carried by its body's cluster).
    weight
        The marker's weight in the marker fit and eq. 5.
    """

    label: str
    body: str | None
    source: str
    weight: float

    @classmethod
    def of(cls, name: str, entry: Any) -> MarkerSpec:
        """From a validated entry: a label (short form) or an object (every key present but ``body``
        where the schema fills the defaults); the paper's six names know their bodies."""
        if isinstance(entry, Mapping):
            return cls(
                label=str(entry["label"]),
                body=str(entry["body"]) if "body" in entry else PAPER_MARKER_BODIES.get(name),
                source=str(entry["source"]),
                weight=float(entry["weight"]),
            )
        return cls(label=str(entry), body=PAPER_MARKER_BODIES.get(name), source="motion", weight=1.0)


@dataclass(frozen=True)
class TaskSpec:
    """The task's contact (``trials.<trial>.task``).

    Attributes
    ----------
    contact
        ``none`` or ``wheel``.
    marker
        The hand marker held on the circle.
    wheel
        (centre (3,), axis (3,), radius) from the config, or None for a circle fit (``wheel:
        fit``, or no wheel given with contact wheel).
    max_residual, min_arc_deg
        The circle fit's bounds (m, degrees).
    hand_turn
        (low, high): the plausible hand turn about the circle's axis per degree of arc, or None
        for no check.
    """

    contact: str
    marker: str
    wheel: tuple[tuple[float, ...], tuple[float, ...], float] | None
    max_residual: float
    min_arc_deg: float
    hand_turn: tuple[float, float] | None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TaskSpec:
        """From a validated ``task`` object (the schema fills the defaults)."""
        w = d.get("wheel")
        wheel = (
            None
            if not isinstance(w, Mapping)
            else (tuple(map(float, w["centre"])), tuple(map(float, w["axis"])), float(w["radius"]))
        )
        return cls(
            contact=str(d["contact"]),
            marker=str(d["marker"]),
            wheel=wheel,
            max_residual=float(d["max_residual"]),
            min_arc_deg=float(d["min_arc_deg"]),
            hand_turn=_hand_turn(d["hand_turn"]),
        )


def _hand_turn(value: Any) -> tuple[float, float] | None:
    """``task.hand_turn`` as (low, high), None for no check (low < high: :func:`validate_config`)."""
    if value is None:
        return None
    low, high = (float(v) for v in value)
    return low, high


@dataclass(frozen=True)
class StaticSpec:
    """A static calibration trial: its file, format (None: from the extension) and window (s)."""

    file: Path
    format: str | None
    window: tuple[float, float]


@dataclass(frozen=True)
class MeasuredLength:
    """A segment length the lab measured (``subject.lengths.<segment>``): metres, and the two
    points it was measured between (the joint centres ``shoulder``, ``elbow``, ``wrist``;
    ``acromion``, the shoulder labels' centroid; or a model marker)."""

    length: float
    start: str
    end: str


SEGMENT_ENDS: dict[str, tuple[str, str]] = {
    "upper_arm": ("shoulder", "elbow"),
    "forearm": ("elbow", "wrist"),
    "hand": ("wrist", "hand"),
}
"""The joint centres (or, for the hand, the hand marker) a segment length runs between by default."""


@dataclass(frozen=True)
class CalibrationSpec:
    """The calibration stage of a trial (``trials.<trial>.calibration``; docs/method.md#calibration).

    Attributes
    ----------
    source
        ``calibration`` (a calibration recording of its own), ``static`` (the static trial) or
        ``motion`` (the motion window).
    file, format, window
        The calibration recording, its format (None: from the extension) and window (s; None:
        the whole recording); for the static and motion sources the static trial's or the
        trial's own.
    frames
        The most calibration frames used.
    segments
        Body -> further technical labels rigid on it.
    shoulder, elbow, wrist
        Each joint's calibration method.
    shoulder_max_sd
        m, the largest SD of a functional shoulder centre in its weakest direction used alone.
    """

    source: str
    file: Path | None
    format: str | None
    window: tuple[float, float] | None
    frames: int
    segments: Mapping[str, tuple[str, ...]]
    shoulder: str
    elbow: str
    wrist: str
    shoulder_max_sd: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], resolve: Any) -> CalibrationSpec:
        """From a validated ``calibration`` object (the schema fills the defaults); ``resolve``
        turns a config path into a path relative to the project root."""
        file = d.get("file")
        source = str(d.get("source") or ("calibration" if file else "motion"))
        window = d.get("window")
        return cls(
            source=source,
            file=resolve(file) if file else None,
            format=d.get("format"),
            window=None if window is None else (float(window[0]), float(window[1])),
            frames=int(d["frames"]),
            segments={b: tuple(map(str, v)) for b, v in (d.get("segments") or {}).items()},
            shoulder=str(d["shoulder"]["method"]),
            elbow=str(d["elbow"]["method"]),
            wrist=str(d["wrist"]["method"]),
            shoulder_max_sd=float(d["shoulder"]["max_sd"]),
        )


def measured_lengths(subject: Mapping[str, Any]) -> dict[str, MeasuredLength]:
    """``subject.lengths`` as :class:`MeasuredLength` per segment (the short form's points are the
    segment's joint centres, :data:`SEGMENT_ENDS`)."""
    out = {}
    for segment, entry in (subject.get("lengths") or {}).items():
        start, end = SEGMENT_ENDS[segment]
        if isinstance(entry, Mapping):
            out[segment] = MeasuredLength(
                float(entry["length"]),
                str(entry["from"]) if "from" in entry else start,
                str(entry["to"]) if "to" in entry else end,
            )
        else:
            out[segment] = MeasuredLength(float(entry), start, end)
    return out


@dataclass(frozen=True)
class ShoulderSpec:
    """Where the shoulder centre is and whether it moves (the object form of ``shoulder``).

    Attributes
    ----------
    mode
        ``fixed`` (one point in space, the paper) or ``moving`` (the shoulder centre s(t) is
        prescribed frame by frame; docs/method.md#moving-shoulder).
    centre
        ``centroid`` of the labels or ``sphere_fit`` (the functional centre in the labels'
        cluster frame, :mod:`armocap.preprocess.shoulder`).
    frame
        The sphere fit's frame: ``cluster`` (the labels' cluster) or ``lab`` (a fixed pivot).
    offset
        Added to the fitted centre in the cluster's frame (m), sphere_fit only.
    max_residual
        Largest RMS residual of the sphere fit (m).
    min_spread_deg
        Least angular spread of the elbow centre about the fitted centre (degrees).
    """

    mode: str
    centre: str
    frame: str
    offset: tuple[float, float, float]
    max_residual: float
    min_spread_deg: float

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ShoulderSpec:
        """From a validated ``shoulder`` object (every key present: the schema fills defaults)."""
        return cls(
            mode=str(d["mode"]),
            centre=str(d["centre"]),
            frame=str(d["frame"]),
            offset=tuple(float(x) for x in d["offset"]),  # type: ignore[arg-type]
            max_residual=float(d["max_residual"]),
            min_spread_deg=float(d["min_spread_deg"]),
        )


def shoulder_labels(entry: Any) -> tuple[str, ...]:
    """The labels of a trial's ``shoulder`` entry, in its list or object form."""
    labels = entry["labels"] if isinstance(entry, Mapping) else entry
    return tuple(str(x) for x in labels)


def shoulder_text(entry: Any) -> str:
    """A trial's shoulder in words, for the report: fixed or moving, and where its centre comes
    from (the labels' centroid, a sphere fit or the calibration stage's centre)."""
    labels = ", ".join(shoulder_labels(entry))
    spec = entry if isinstance(entry, Mapping) else {}
    mode, centre = spec.get("mode", "fixed"), spec.get("centre", "centroid")
    if centre == "sphere_fit" and spec.get("frame", "cluster") == "lab":
        source = "a sphere fit of the elbow centre about a point fixed in the lab"
    elif centre == "sphere_fit":
        source = f"a sphere fit of the elbow centre in the cluster frame of {labels}"
    elif centre == "calibrated":
        source = f"the calibration stage's centre, carried by {labels}"
    else:
        source = f"the centroid of {labels}"
    if mode == "moving":
        return f"moving: it follows {source}, frame by frame"
    return f"fixed in space: {source}" + (" (the paper's shoulder)" if centre == "centroid" else "")


@dataclass(frozen=True)
class TrialConfig:
    """One trial's settings (the ``trials.<name>`` entry, with defaults filled in).

    ``file`` and ``truth`` are resolved against ``root`` (the project root) when relative.
    """

    name: str
    file: Path
    window: tuple[float, float]
    markers: Mapping[str, str]
    shoulder: tuple[str, ...]
    vertical: str
    height: float
    mass: float
    hand_offset: tuple[float, float, float]
    shoulder_max_motion: float | None
    format: str | None = None  # absent: from the extension
    truth: Path | None = None  # absent: no ground truth
    shoulder_spec: ShoulderSpec | None = None  # absent (the list form): a fixed centroid
    marker_specs: Mapping[str, MarkerSpec] | None = None  # absent: the paper's six, short form
    static: StaticSpec | None = None  # absent: no static trial
    clusters: Mapping[str, tuple[str, ...]] | None = None  # absent: no technical clusters
    personalise_from: str | None = None  # absent: first_frame
    task: TaskSpec | None = None  # absent: no contact
    personalise_method: str | None = None  # absent: landmarks (the paper's)
    calibration: CalibrationSpec | None = None  # absent: the motion window, every joint as the paper
    lengths: Mapping[str, MeasuredLength] | None = None  # absent: no measured segment lengths

    @property
    def specs(self) -> dict[str, MarkerSpec]:
        """Every model marker's spec, in the trial's order (absent: the labels of ``markers``
        with the paper's bodies)."""
        if self.marker_specs is not None:
            return dict(self.marker_specs)
        return {m: MarkerSpec.of(m, label) for m, label in self.markers.items()}

    @property
    def method(self) -> str:
        """The personalisation method: ``landmarks`` (absent: the paper's), ``functional`` or ``optimised``."""
        return self.personalise_method or "landmarks"

    @property
    def shoulder_mode(self) -> str:
        """``fixed`` or ``moving`` (the list form of ``shoulder`` is fixed)."""
        return "fixed" if self.shoulder_spec is None else self.shoulder_spec.mode

    @property
    def shoulder_centre(self) -> str:
        """``centroid``, ``sphere_fit`` or ``calibrated`` (the list form of ``shoulder`` is the centroid)."""
        return "centroid" if self.shoulder_spec is None else self.shoulder_spec.centre

    @classmethod
    def from_dict(cls, name: str, d: Mapping[str, Any], root: str | Path = ".") -> TrialConfig:
        root = Path(root)

        def resolve(p: str) -> Path:
            path = Path(p)
            return path if path.is_absolute() else root / path

        try:
            if not isinstance(d["window"], list | tuple):
                raise ConfigError(
                    "window auto is found in the recording before the trial is read "
                    "(armocap.pipeline.windows.resolved_entry)",
                    trial=name,
                    field="window",
                )
            specs = {m: MarkerSpec.of(m, e) for m, e in d["markers"].items()}
            static = d.get("static")
            return cls(
                name=name,
                file=resolve(d["file"]),
                window=(float(d["window"][0]), float(d["window"][1])),
                markers={m: spec.label for m, spec in specs.items()},
                marker_specs=specs,
                static=None
                if static is None
                else StaticSpec(
                    file=resolve(static["file"]),
                    format=static.get("format"),
                    window=(float(static["window"][0]), float(static["window"][1])),
                ),
                clusters={b: tuple(map(str, v)) for b, v in (d.get("clusters") or {}).items()} or None,
                personalise_from=str(d["personalise"]["from"]),
                personalise_method=str(d["personalise"]["method"]),
                calibration=CalibrationSpec.from_dict(d["calibration"], resolve)
                if "calibration" in d
                else None,
                lengths=measured_lengths(d["subject"]) or None,
                task=TaskSpec.from_dict(d["task"]) if has_wheel(d) else None,
                shoulder=shoulder_labels(d["shoulder"]),
                shoulder_spec=(
                    ShoulderSpec.from_dict(d["shoulder"]) if isinstance(d["shoulder"], Mapping) else None
                ),
                vertical=str(d["vertical"]),
                height=float(d["subject"]["height"]),
                mass=float(d["subject"]["mass"]),
                format=d.get("format"),
                hand_offset=tuple(float(x) for x in d["hand_offset"]),  # type: ignore[arg-type]
                truth=resolve(d["truth"]) if d.get("truth") else None,
                shoulder_max_motion=(
                    None if d["shoulder_max_motion"] is None else float(d["shoulder_max_motion"])
                ),
            )
        except KeyError as exc:
            raise ConfigError(f"missing key {exc}", trial=name, field=f"trials.{name}.{exc.args[0]}") from exc

    def gravity(self, g: float = STANDARD_GRAVITY) -> np.ndarray:
        """Gravity vector in the lab frame (m/s^2), pointing down the configured vertical axis."""
        return gravity_vector(self.vertical, g)


def gravity_vector(vertical: str, g: float = STANDARD_GRAVITY) -> np.ndarray:
    """Gravity (m/s^2) for the lab's up axis ``vertical`` (one of +x -x +y -y +z -z)."""
    if vertical not in VERTICAL_AXES:
        raise ConfigError(
            f"vertical axis must be one of {sorted(VERTICAL_AXES)}, got {vertical!r}", field="vertical"
        )
    v = np.zeros(3)
    v[VERTICAL_AXES[vertical]] = -g if vertical.startswith("+") else g
    return v


def merged_cleaning(global_cleaning: Mapping[str, Any], trial: Mapping[str, Any]) -> dict[str, Any]:
    """The global cleaning settings with a trial's own overrides applied (one level deep)."""
    out = copy.deepcopy(dict(global_cleaning))
    for key, value in (trial.get("cleaning") or {}).items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def trial_start(config: Mapping[str, Any], trial: str) -> str:
    """The start of ``trial``'s window (docs/method.md#at-rest-start) in a validated config: the
    trial's own ``start`` where it has one, else ``ocp.start``."""
    entry = config["trials"][trial]
    return str(entry["start"] if "start" in entry else config["ocp"]["start"])
