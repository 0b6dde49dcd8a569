# A lab's marker set: technical clusters on every segment and anatomical landmarks located once in
# a static calibration trial (CAST). The UE ADL database's forward reach to a target.
#
# The files are the UE ADL database's subject ADL001 (M. Huang, San Francisco State University;
# MIT licence): https://github.com/MiaH-kin/UE_ADLdatabase, folder ADL001: ADL001FR1.csv (reaching
# forward, right arm, trial 1) and ADL001_static.csv (the static trial). They are not shipped with armocap:
# download them to data/raw/ (or change `file` and `static.file` below), then run
#
#   snakemake -j2 --configfile config/examples/ue_adl_reach.yaml --replace-workflow-config
#
# What is in the files: Vicon Nexus CSV exports, 100 Hz, millimetres, Z up, labels prefixed with
# the subject ("ADL001:", matched without writing it). Four-marker clusters on the acromion
# (RSHO1-4), upper arm (RUAR1-4), forearm (RLAR1-4) and hand (RHAN1-4); the epicondyles (RMEP, RLEP)
# and styloids (RSPR, RSPU) were marked for the static trial only and are empty in the motion
# trials, so they are landmarks of the static trial carried by the upper arm's and forearm's
# clusters (source: static). There is no olecranon marker: the marker set has no el_tip. The hand
# marker is RFB (finger base, tracked), and three of the hand cluster's markers join the fit as
# extra markers on the hand, which pins the hand's rotation about its long axis (one hand marker
# alone cannot); RHAN1 jumps by 11 mm in one sample at frame 78 of the drinking trial (the swap
# check stops there), so it is left out.
#
# The window: the reach, frames 60-151 (0.60-1.51 s; the database's notes: rest 0-63, reach
# 63-151 (elbow from 103 to 30 degrees of flexion), hold at the target 151-339).
#
# The shoulder: a sphere fit of the elbow centre in the acromion cluster RSHO1-4's frame, the
# centre following the cluster (mode moving: the cluster moves up to 24 mm in these tasks). Both
# candidate fits, over the whole recording (radius, RMS residual, spread in the narrower direction):
#   drinking (DR1): lab 308 mm, 1.92 mm, 2.1 deg; acromion cluster 244 mm, 0.70 mm, 2.9 deg
#   reach (FR1):    lab 490 mm, 0.85 mm, 1.5 deg; acromion cluster 269 mm, 0.19 mm, 1.1 deg
# The cluster's frame explains the elbow's path 3-4 times better than a point fixed in the lab,
# and the lab fit of the reach is degenerate (a 0.49 m upper arm, refused by personalisation).
# Neither recording moves the shoulder in two directions, so both fits are weakly determined along
# the humerus' main rotation axis (the spreads lie below the default min_spread_deg of 10): the
# centre may slide a few centimetres along it, which is why min_spread_deg is lowered to 1 degree
# here, knowingly. Inverse kinematics' marker RMS with this centre: 6.3 mm (drinking), 4.6 mm
# (reach); with the labels' centroid fixed: 6.3 and 4.3 mm.
#
# Personalisation: from the window's first frame. personalise.from: static works here too (every
# marker and the shoulder labels are in the static trial), but fits worse: the marker fit's RMS is
# 19.5 mm against 4.6 mm. The sphere-fit shoulder centre is weakly determined along the humerus'
# main rotation axis; carried into the static pose, where the humerus sits otherwise relative to
# the acromion cluster, it puts the upper arm somewhere else than the motion trial does.
#
# The subject: ADL001 is 1.70 m tall (the database's notes); the body mass is not given: 60 kg is
# an assumption (it scales de Leva's segment masses and inertias, hence the torques only).

trials:
  ue_adl_reach:
    file: data/raw/ADL001FR1.csv
    format: vicon_csv
    window: [0.60, 1.51]
    markers:
      el_in: {label: RMEP, source: static}
      el_out: {label: RLEP, source: static}
      wr_th: {label: RSPR, source: static}
      wr_pi: {label: RSPU, source: static}
      hand: RFB
      hand_2: {label: RHAN2, body: hand}
      hand_3: {label: RHAN3, body: hand}
      hand_4: {label: RHAN4, body: hand}
    static:
      file: data/raw/ADL001_static.csv
      format: vicon_csv
      window: [0.0, 0.40]
    clusters:
      upper_arm: [RUAR1, RUAR2, RUAR3, RUAR4]
      forearm: [RLAR1, RLAR2, RLAR3, RLAR4]
      hand: [RHAN1, RHAN2, RHAN3, RHAN4]
    shoulder:
      labels: [RSHO1, RSHO2, RSHO3, RSHO4]
      mode: moving
      centre: sphere_fit
      frame: cluster
      min_spread_deg: 1.0
    vertical: +z
    subject: {height: 1.70, mass: 60.0}
