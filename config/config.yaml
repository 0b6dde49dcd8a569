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
    shoulder_max_motion: 0.05   # m; the model's shoulder is fixed: more motion in the window is an error
    vertical: +y
    subject: {height: 1.76, mass: 75.0}
    hand_offset: [0.0, 0.0, 0.0]
    truth: data/raw/steering_quarter_turn.truth.tsv

cleaning:
  gap_fill: cubic      # linear | cubic | none (left open: the solver skips missing markers)
  max_gap: 0.10        # s; a longer gap inside the window is an error
  # marker swap check on pairs of markers on one segment (epicondyles; olecranon and styloids;
  # shoulder labels): an error names the labels and frames where their distance jumps by more
  # than swap_jump (a fraction of the distance) from one sample to the next, or their direction
  # turns by more than swap_turn
  swap_jump: 0.2       # per sample (the shipped trial: at most 0.021); null turns it off
  swap_turn: 135       # degrees per sample (the shipped trial: at most 3.6)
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

mechanics_checks:
  # Rule verify_mechanics: does the integrator conserve what it must on this arm? Free motion
  # (no gravity) and the same start with gravity, from random joint rates drawn with `seed`,
  # for `duration` s at step `h` (gravity at h/2); then a step-size study from h to h/16.
  seed: 0
  duration: 10.0   # s
  h: 0.01          # s

ocp:
  # eps = (1 + epsilon_slack) x the marker fit's residual sum (paper: eps = 0.0218 m^2 from its
  # marker fit). With no slack the feasible set collapses to the marker fit's own solution.
  epsilon_slack: 0.05
  # at reduced rates: included_residual (the marker fit's residual on the included nodes) or
  # proportional (the full-rate eps times the fraction of included nodes); see README.
  epsilon_rule: included_residual
  u_bound: 0.25         # |u_i| per step (Cayley parameter; 0.25 = 14.3 degrees per 10 ms)
  tau_bound: null       # N m; null = unbounded, as in the paper
  check_tolerance: 1.0e-8

solver:
  name: ipopt           # ipopt (exact Hessian, default) | sqpmethod (CasADi's SQP, the paper's method)
  max_iter: 1000        # per solve; hitting it is a failed solve
  max_wall_time: 60     # s per solve; hitting it is a failed solve
  ipopt: {tol: 1.0e-8, constr_viol_tol: 1.0e-10}   # solutions are re-checked: |g|, |eq. 2| <= ocp.check_tolerance
  sqpmethod:            # CasADi's options (passed through) and armocap's three (README, "Solvers")
    qpsol: qrqp                 # active set on the exact KKT system: the Hessian is indefinite, its reduced one is not
    tol_pr: 1.0e-10             # sqpmethod's tolerances are absolute: |g| in the NLP's units
    tol_du: 1.0e-6
    max_iter_ls: 12             # backtracking steps; CasADi's 3 diverge on the reduced-rate guesses
    eq5_multiplier_floor: 1.0   # curvature for feasible's QPs (its Lagrangian Hessian is ~0)
    hessian_shift: 1.0e-8       # at reduced rates the left-out nodes have no curvature
    lift_residual_sum: true     # eq. 5 through running sums: no dense row for qrqp's QR

grid:
  objectives: [feasible, min_torque, min_torque_change]
  inits: [constant, linear]
  rates: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]   # every n-th sample: 100 Hz down to 7.69 Hz
