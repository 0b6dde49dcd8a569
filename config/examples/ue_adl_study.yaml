# A study: four subjects of the UE ADL database, a drinking task and a forward reach each (right
# arm, trial 1), one trial sheet, the subjects' anthropometry and one shared calibration per
# subject, every trial's joint angles against the lab's own.
#
# The files are the UE ADL database's (M. Huang, San Francisco State University; MIT licence):
# https://github.com/MiaH-kin/UE_ADLdatabase, folders ADL001, ADL003, ADL004 and ADL005:
# ADL00<k>DR1.csv and ADL00<k>FR1.csv (drinking and forward reach, right arm, trial 1), their
# ADL00<k>DR1angles.csv and ADL00<k>FR1angles.csv (the lab's joint angles) and ADL00<k>_static.csv
# (the static trial). They are not shipped with armocap: download them to data/raw/, then run
#
#   snakemake -j2 --configfile config/examples/ue_adl_study.yaml --replace-workflow-config
#
# The trial sheet (config/examples/ue_adl_study.tsv) has one row per trial: its recording,
# subject, static trial and the lab's angles file. What every trial shares is below in
# trial_defaults: the marker set of config/examples/ue_adl_drinking.yaml (clusters on the acromion,
# upper arm and forearm; the epicondyles and styloids from the static trial), the moving
# shoulder at the calibrated centre and the optimised personalisation. The hand is the finger-base
# marker RFB alone (with the styloids it gives the wrist's two angles): each of the hand cluster's
# markers jumps by 11-13 mm in one sample somewhere in these trials (RHAN1 at 0.78 s and RHAN4 at
# 5.98 s of ADL001's drinking, RHAN3 at 0.76 s of ADL003's reach), which the swap check refuses.
# The static window is the first 0.25 s (ADL003's and ADL004's static trials last 0.30 s).
#
# The window: the whole movement, from its onset to its offset where the index fingertip's speed
# (RFTP) crosses 3 % of its peak (window: auto, docs/method.md#movement-onset), as the database's
# own angle files are cut.
#
# The subjects (the database's ADLinfo.xlsx): height (m), mass (kg) and the right upper arm (RUA)
# and forearm (RLA) lengths (mm). The sheet does not say between which landmarks the lengths were
# taken; the usual anthropometric ones are assumed (acromion to lateral epicondyle, lateral
# epicondyle to radial styloid). Each subject's calibration runs once over its drinking trial's
# recording (ADL001's first 5.9 s, as config/examples/ue_adl_drinking.yaml), which moves every
# joint, and both of its trials share it: the shoulder fused from SCoRE and the acromion offset, the
# elbow from SCoRE fused with the epicondyles, the wrist the styloids' midpoint (a functional wrist
# needs the hand's pose, which the finger-base marker alone does not give).
#
# The lab's angles: the angle files have no time column; their "Finger Velocity" column follows the
# fingertip's speed frame by frame, so their first row is put on the recording's clock at the lag
# where that column correlates best with RFTP's speed (reference.time.match). The elbow's flexion,
# the forearm's rotation and the wrist's angles are mapped; the lab's conventions (its zero pose,
# axes and signs) are not stated by the database: docs/method.md#the-labs-own-angles gives what
# explains the offsets that remain, with the numbers. The lab's elbow flexion is zero in the static
# trial's posture (seated, elbow flexed), so armocap's angles are compared less its own there
# (reference.zero: static: the model posed by IK of the static trial's mean markers).
#
# The grid: minimal torque change, linear guess, at 100, 25 and 8.33 Hz (n = 1, 4, 12): a study's
# question is the error across trials against rate, not every objective.

trial_sheet: config/examples/ue_adl_study.tsv

trial_defaults:
  format: vicon_csv
  window: {auto: {marker: RFTP, threshold: 0.03}}
  markers:
    el_in: {label: RMEP, source: static}
    el_out: {label: RLEP, source: static}
    wr_th: {label: RSPR, source: static}
    wr_pi: {label: RSPU, source: static}
    hand: RFB
  static:
    format: vicon_csv
    window: [0.0, 0.25]
  clusters:
    upper_arm: [RUAR1, RUAR2, RUAR3, RUAR4]
    forearm: [RLAR1, RLAR2, RLAR3, RLAR4]
  shoulder:
    labels: [RSHO1, RSHO2, RSHO3, RSHO4]
    mode: moving
    centre: calibrated
  vertical: +z
  forward: +y
  side: right
  thorax: {right: [RSHO1, RSHO2, RSHO3, RSHO4], left: [LSHO1, LSHO2, LSHO3, LSHO4], sternum: STRN}
  personalise: {method: optimised}
  reference:
    format: csv
    zero: static
    columns:
      elbow_flexion: elbow flexion-extension
      forearm_pronation: forearm pronation-supination
      wrist_flexion: wrist flexion-extension
      wrist_deviation: wrist radial-ulnar deviation
    time: {match: Finger Velocity, marker: RFTP}

subjects:
  ADL001:
    height: 1.702
    mass: 96.0
    lengths:
      upper_arm: {length: 0.325, from: acromion, to: el_out}
      forearm: {length: 0.255, from: el_out, to: wr_th}
    calibration: &calibration
      file: data/raw/ADL001DR1.csv
      format: vicon_csv
      window: [0.0, 5.9]
      segments:
        upper_arm: [RUAR1, RUAR2, RUAR3, RUAR4]
        forearm: [RLAR1, RLAR2, RLAR3, RLAR4]
      shoulder: {method: fused}
      elbow: {method: functional}
      wrist: {method: landmarks}
  ADL003:
    height: 1.80
    mass: 100.0
    lengths:
      upper_arm: {length: 0.315, from: acromion, to: el_out}
      forearm: {length: 0.250, from: el_out, to: wr_th}
    calibration: {<<: *calibration, file: data/raw/ADL003DR1.csv, window: [0.0, 8.2]}
  ADL004:
    height: 1.524
    mass: 54.4
    lengths:
      upper_arm: {length: 0.280, from: acromion, to: el_out}
      forearm: {length: 0.240, from: el_out, to: wr_th}
    calibration: {<<: *calibration, file: data/raw/ADL004DR1.csv, window: [0.0, 5.4]}
  ADL005:
    height: 1.93
    mass: 90.0
    lengths:
      upper_arm: {length: 0.330, from: acromion, to: el_out}
      forearm: {length: 0.260, from: el_out, to: wr_th}
    calibration: {<<: *calibration, file: data/raw/ADL005DR1.csv, window: [0.0, 12.3]}

grid:
  rates: [1, 4, 12]
  objectives: [min_torque_change]
  inits: [linear]
  ablation: null
