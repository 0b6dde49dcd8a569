# armocap configuration: the science (trials, cleaning, grid, tolerances); machines (cores,
# cluster) live in profiles/. Validated against config/schema.yaml, which holds every default:
# this file lists the trials, and a key written here (cleaning, sta, mechanics_checks, ocp,
# solver, grid) overrides the schema's default. config/README.md describes every key.
#
# Add a trial by adding one entry under `trials:` (or put trials in a second file and pass it
# with `snakemake --configfile config/config.yaml my_trials.yaml`).

trials:
  steering:
    # Synthetic quarter turn of a steering wheel, right hand, made by `python -m armocap.synth`
    # (deterministic, seeded). OptiTrack Motive CSV, millimetres, 100 Hz, Y up.
    file: data/raw/steering_quarter_turn.csv
    format: optitrack_csv
    window: [0.20, 0.69]
    markers:
      el_in: RElbowIn
      el_out: RElbowOut
      el_tip: RElbowTip
      wr_th: RWristThumb
      wr_pi: RWristPinky
      hand: Hand
    shoulder: ["Shoulder:Marker1", "Shoulder:Marker2", "Shoulder:Marker3"]
    vertical: +y
    subject: {height: 1.76, mass: 75.0}
    truth: data/raw/steering_quarter_turn.truth.tsv
    # The steering wheel: a circle fitted to the hand's path (docs/method.md#task-contact). The
    # paper's grid holds no contact (task.contact none); the ablation below adds the rim as a
    # constraint.
    task: {wheel: fit}

# Beyond the paper (docs/method.md#levers): besides the paper's 78 solves, min. torque change from
# the linear guess at every rate with each lever alone and all three together, each with its own
# marker fit and epsilon, under results/<trial>/variants/<variant>/.
grid:
  ablation:
    objectives: [min_torque_change]
    inits: [linear]
    contact: [wheel]
    weights: [sta]
    marker_sets: {no_tip: [el_in, el_out, wr_th, wr_pi, hand]}
    together: true
