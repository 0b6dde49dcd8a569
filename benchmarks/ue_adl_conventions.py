"""Which definition of elbow flexion the UE ADL database's own angles use: numbers per trial.

Run: ``python benchmarks/ue_adl_conventions.py [--data DIR] [--results DIR]``.  ``DIR`` holds the
database's files (``ADL00<k>DR1.csv``, ``ADL00<k>FR1.csv``, their ``...angles.csv`` and
``ADL00<k>_static.csv``; default ``data/raw``); ``--results`` a run of
``config/examples/ue_adl_study.yaml`` (default ``results``), whose IK angles join the table where
they exist.  Prints, per trial of subjects ADL001, ADL003, ADL004 and ADL005 (drinking and forward
reach), the lab's elbow flexion against each definition: the correlation, the mean offset (the
lab's minus the definition's), the RMS difference and the RMS with the offset removed (deg); then
the medians and ranges over the trials.  Never asserts.

The definitions, all from the same markers (the epicondyles RMEP/RLEP and the styloids RSPR/RSPU of
the static trial carried by the upper arm's and forearm's clusters, RUAR1-4 and RLAR1-4, by a
least-squares rigid fit per frame; RGTH, the greater tubercle, carried likewise):

* ``included``: the angle between the humerus's long axis (RGTH to the epicondyles' midpoint) and
  the forearm's (that midpoint to the styloids' midpoint), 0 with the arm straight;
* ``static zero``: the forearm cluster's rotation relative to the upper arm's since the static
  trial, as a Z-X-Y Cardan sequence in the humerus's frame of the static trial (Y along the
  humerus, Z the epicondyle axis): its first angle is the flexion since the static posture;
* ``armocap IK``: armocap's ISB elbow flexion of the IK (docs/method.md#joint-angles), from a run's
  ``results/<trial>/angles.tsv``.

The lab's rows are put on the recording's clock by their ``Finger Velocity`` column matched
against the fingertip RFTP's speed (armocap.analysis.reference.match_offset).
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.spatial.transform import Rotation

from armocap.analysis.reference import match_offset
from armocap.io.readers import read_recording
from armocap.preprocess.onset import marker_speed
from armocap.preprocess.shoulder import rigid_fit

SUBJECTS = ("ADL001", "ADL003", "ADL004", "ADL005")
TASKS = {"DR1": "drinking", "FR1": "reach"}
UPPER = ["RUAR1", "RUAR2", "RUAR3", "RUAR4"]
FORE = ["RLAR1", "RLAR2", "RLAR3", "RLAR4"]


def _static_mean(static, labels):
    return np.nanmean(static.positions(labels), axis=0)


def _poses(rec, reference):
    """Per frame the rotation (lab <- static) and origin of a cluster (NaN where a marker is missing)."""
    x = rec.positions(reference[1])
    rot = np.full((len(x), 3, 3), np.nan)
    org = np.full((len(x), 3), np.nan)
    w = np.ones(len(reference[1]))
    for k in range(len(x)):
        if np.isfinite(x[k]).all():
            rot[k], org[k], _ = rigid_fit(reference[0], x[k], w)
    return rot, org


def _carry(rot, org, points):
    return np.einsum("tij,pj->tpi", rot, points) + org[:, None, :]


def _angle(u, v):
    c = np.sum(u * v, axis=1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def definitions(data: Path, subject: str, task: str):
    """The lab's elbow flexion and each definition's, on the lab's rows."""
    static = read_recording(data / f"{subject}_static.csv", "vicon_csv")
    rec = read_recording(data / f"{subject}{task}.csv", "vicon_csv")
    lab = pd.read_csv(data / f"{subject}{task}angles.csv")
    t = rec.times()
    speed = marker_speed(t, rec.positions(["RFTP"])[:, 0])
    match = match_offset(lab["Finger Velocity"].to_numpy(float), speed, t)
    rows = slice(match["lag_frames"], match["lag_frames"] + len(lab))
    up_ref = (_static_mean(static, UPPER), UPPER)
    fo_ref = (_static_mean(static, FORE), FORE)
    ru, ou = _poses(rec, up_ref)
    rf, of = _poses(rec, fo_ref)
    lm = _static_mean(static, ["RGTH", "RMEP", "RLEP", "RSPR", "RSPU"])
    gth, mep, lep = _carry(ru, ou, lm[:3]).transpose(1, 0, 2)
    spr, spu = _carry(rf, of, lm[3:]).transpose(1, 0, 2)
    ejc, wjc = 0.5 * (mep + lep), 0.5 * (spr + spu)
    out = {"included": _angle(ejc - gth, wjc - ejc)[rows]}
    y = lm[0] - 0.5 * (lm[1] + lm[2])
    y /= np.linalg.norm(y)
    z = (lm[2] - lm[1]) - ((lm[2] - lm[1]) @ y) * y
    z /= np.linalg.norm(z)
    frame = np.column_stack([np.cross(y, z), y, z])  # humerus frame of the static trial, lab <- humerus
    # the forearm cluster's rotation relative to the upper arm's since the static trial, in the
    # humerus frame: F^T Ru^T Rf F
    rel = np.einsum("ji,tkj,tkl,lm->tim", frame, ru, rf, frame)
    ok = np.isfinite(rel).all(axis=(1, 2))
    flex = np.full(len(rel), np.nan)
    flex[ok] = Rotation.from_matrix(rel[ok]).as_euler("ZXY", degrees=True)[:, 0]
    out["static zero"] = flex[rows]
    return lab["elbow flexion-extension"].to_numpy(float), t[rows], out, match


def measures(lab: np.ndarray, ours: np.ndarray) -> dict[str, float]:
    ok = np.isfinite(lab) & np.isfinite(ours)
    d = lab[ok] - ours[ok]
    return {
        "n": int(ok.sum()),
        "corr": float(np.corrcoef(lab[ok], ours[ok])[0, 1]),
        "offset_deg": float(d.mean()),
        "rms_deg": float(np.sqrt(np.mean(d**2))),
        "rms_centred_deg": float(d.std()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("data/raw"))
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    print(
        f"machine: {platform.node()}, {platform.processor() or platform.machine()}, Python {platform.python_version()}"
    )
    rows = []
    for subject in SUBJECTS:
        for task, name in TASKS.items():
            lab, t, defs, match = definitions(args.data, subject, task)
            trial = f"{subject.lower()}_{name}"
            angles = args.results / trial / "angles.tsv"
            if angles.exists():
                table = pd.read_csv(angles, sep="\t")
                ik = table[table["source"] == "ik"]
                defs["armocap IK"] = np.interp(t, ik["t"], ik["elbow_flexion_deg"], left=np.nan, right=np.nan)
            for definition, values in defs.items():
                rows.append(
                    {
                        "trial": trial,
                        "definition": definition,
                        "lag_frames": match["lag_frames"],
                        **measures(lab, values),
                    }
                )
    table = pd.DataFrame(rows)
    with pd.option_context("display.width", 160, "display.max_rows", 200):
        print(table.round(3).to_string(index=False))
        summary = table.groupby("definition")[["corr", "offset_deg", "rms_deg", "rms_centred_deg"]].agg(
            ["median", "min", "max"]
        )
        print(summary.round(2).to_string())


if __name__ == "__main__":
    main()
