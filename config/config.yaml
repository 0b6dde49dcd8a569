# armocap configuration: the science (trials, cleaning, grid, tolerances).
# Machines (cores, cluster) live in profiles/. Validated against config/schema.yaml.
#
# Add a trial by adding one entry under `trials:` (or put trials in a second file and pass it
# with `snakemake --configfile my_trials.yaml`). See README.md, "Adding a trial".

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
    hand_offset: [0.0, 0.0, 0.0]
    truth: data/raw/steering_quarter_turn.truth.tsv

cleaning:
  gap_fill: cubic      # linear | cubic | none (left open: the solver skips missing markers)
  max_gap: 0.10        # s; a longer gap inside the window is an error
  lowpass:
    enabled: false     # the paper used raw positions
    cutoff_hz: 6.0
    order: 4

sta:
  pairs:
    - {a: el_in, b: el_out, name: "Lateral/medial epicondyl"}
    - {a: el_tip, b: wr_pi, name: "elbow tip/ulnar styloid"}
    - {a: el_tip, b: wr_th, name: "elbow tip/radial styloid"}
    - {a: wr_pi, b: wr_th, name: "ulnar/radial styloid"}
