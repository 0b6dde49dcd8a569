$schema: "http://json-schema.org/draft-07/schema#"
description: >
  armocap configuration. The science lives here (trials, cleaning, grid, tolerances);
  machines (cores, cluster) live in profiles/.
type: object
additionalProperties: false
definitions:
  label:
    type: string
    minLength: 1
  contact_axis:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [none, wheel]}
  weights_axis:
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, enum: [uniform, sta]}
  marker_sets:
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9][A-Za-z0-9_]*$"}
    additionalProperties:
      type: [string, array]
      if: {type: string}
      then: {enum: [all]}
      minItems: 1
      uniqueItems: true
      items: {type: string, minLength: 1}
  cleaning:
    type: object
    additionalProperties: false
    properties:
      gap_fill:
        description: how gaps (occlusions) are filled; 'none' leaves them open for the solver to skip
        type: string
        enum: [linear, cubic, none]
        default: cubic
      max_gap:
        description: longest gap (s) that may be filled; a longer gap inside the window is an error
        type: number
        exclusiveMinimum: 0
        default: 0.1
      swap_jump:
        description: >
          marker swap check: largest change of the distance between two markers on one segment
          (epicondyles; olecranon and styloids; shoulder labels) from one sample to the next, as
          a fraction of the shorter of the two distances (0.2 = 20 %); a larger jump inside the window
          is an error naming the labels and the frames. Soft-tissue artefacts change these
          distances smoothly (the shipped trial: at most 2.1 % per sample). null turns the check
          off
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.2
      swap_turn:
        description: >
          marker swap check: largest turn (degrees) of the direction between two markers on one
          segment from one sample to the next; two labels exchanged on one segment reverse it
          (180 degrees) without changing their distance
        type: number
        exclusiveMinimum: 0
        maximum: 180
        default: 135
      cluster_max_residual:
        description: >
          the largest RMS residual (m) of a technical cluster's rigid fit in a frame; beyond it (a
          loose or swapped marker) the landmarks it carries are missing in that frame, a gap
          filled or refused as any gap
        type: number
        exclusiveMinimum: 0
        default: 0.005
      outliers:
        description: >
          outliers in time (config/README.md#outliers-in-time): in every marker, cluster label,
          carried landmark and the shoulder centre, a sample whose acceleration goes beyond the
          series' bound max(min_acceleration, factor x its 95th-percentile acceleration) is removed
          and becomes a gap (filled or refused like any gap); a run of more than max_run removals
          is a step and is given back; a step faster than max_speed that is not a spike is refused
        type: object
        additionalProperties: false
        properties:
          enabled:
            type: boolean
            default: true
          factor:
            description: how many times the series' 95th-percentile acceleration a sample may reach
            type: number
            exclusiveMinimum: 0
            default: 20
          min_acceleration:
            description: >
              m/s^2: no bound below it (about 50 g; the real recordings shipped with the tests reach
              at most 509 m/s^2, a wand at 200 Hz)
            type: number
            exclusiveMinimum: 0
            default: 500
          max_run:
            description: the longest run of consecutive outlier samples that is a spike (samples)
            type: integer
            minimum: 1
            default: 3
          max_speed:
            description: >
              m/s: no step between two samples may be faster (above the release speed of an elite
              baseball pitch, about 40 m/s, the fastest a hand moves); a faster one is refused
            type: number
            exclusiveMinimum: 0
            default: 50
        default: {}
      fit_filled:
        description: >
          whether gap-filled samples (the clean table's <marker>_filled = 1) count as measurements
          in the fits: inverse kinematics, the marker fit, eq. 5 of every solve and the ik_spline
          baseline. false (default): they are treated as missing (NaN) there, as a gap left open
          is; the clean table keeps the filled values (Table 1, the figures). The held-out residual
          never counts them
        type: boolean
        default: false
      lowpass:
        type: object
        additionalProperties: false
        properties:
          enabled:
            type: boolean
            default: false
          cutoff_hz:
            description: zero-lag Butterworth cut-off frequency (Hz)
            type: number
            exclusiveMinimum: 0
            default: 6.0
          order:
            type: integer
            minimum: 1
            maximum: 8
            default: 4
        default: {}
    default: {}
  measured_length:
    type: [number, object]
    exclusiveMinimum: 0
    additionalProperties: false
    required: [length]
    properties:
      length: {type: number, exclusiveMinimum: 0, description: the measured length (m)}
      from: {type: string, minLength: 1, description: the point it was measured from}
      to: {type: string, minLength: 1, description: the point it was measured to}
  cleaning_override:
    description: per-trial overrides of the global cleaning settings (no defaults here)
    type: object
    additionalProperties: false
    properties:
      gap_fill: {type: string, enum: [linear, cubic, none]}
      max_gap: {type: number, exclusiveMinimum: 0}
      swap_jump: {type: [number, "null"], exclusiveMinimum: 0}
      swap_turn: {type: number, exclusiveMinimum: 0, maximum: 180}
      fit_filled: {type: boolean}
      cluster_max_residual: {type: number, exclusiveMinimum: 0}
      outliers:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean}
          factor: {type: number, exclusiveMinimum: 0}
          min_acceleration: {type: number, exclusiveMinimum: 0}
          max_run: {type: integer, minimum: 1}
          max_speed: {type: number, exclusiveMinimum: 0}
      lowpass:
        type: object
        additionalProperties: false
        properties:
          enabled: {type: boolean}
          cutoff_hz: {type: number, exclusiveMinimum: 0}
          order: {type: integer, minimum: 1, maximum: 8}
properties:
  trial_sheet:
    description: >
      a tab-separated trial sheet, one row per trial (columns: config/trials.schema.yaml), read
      besides trials; each row becomes trials.<trial> built on trial_defaults. null: no sheet
    type: [string, "null"]
  trial_defaults:
    description: >
      the part of a trial entry every row of the trial sheet shares (markers, shoulder, vertical,
      ...); a row's columns override it. Not applied to the trials written under trials
    type: object
  side_defaults:
    description: >
      per side of the body, a part of a trial entry merged over trial_defaults for the sheet's rows
      whose side column names it (e.g. the R- or L-prefixed labels)
    type: object
    additionalProperties: false
    properties:
      right: {type: object}
      left: {type: object}
  subjects:
    description: >
      subject id -> anthropometry, static trial and calibration shared by the trials that name
      it (trials.<trial>.subject: <id>); the trials of a subject share one calibration,
      results/subjects/<subject>/calibration.json. Each entry is checked in full (the trial's
      forms of subject, static and calibration) before the trials take it
    type: object
    propertyNames:
      pattern: "^[A-Za-z0-9_-]+$"
    additionalProperties:
      type: object
      additionalProperties: false
      properties:
        height: {type: number, description: body height (m), as trials.<trial>.subject.height}
        mass: {type: number, description: body mass (kg), as trials.<trial>.subject.mass}
        lengths: {type: object, description: as trials.<trial>.subject.lengths}
        static: {type: object, description: as trials.<trial>.static}
        calibration: {type: object, description: as trials.<trial>.calibration}
  trials:
    description: one entry per recording; the name becomes results/<name>/
    type: object
    minProperties: 1
    propertyNames:
      pattern: "^[A-Za-z0-9_-]+$"
    additionalProperties:
      type: object
      additionalProperties: false
      required: [file, window, markers, shoulder, vertical, subject]
      properties:
        file:
          description: the recording, relative to the project root or absolute
          type: string
          minLength: 1
        format:
          description: >
            file format; if absent, taken from the extension (.csv optitrack_csv, .c3d, .trc);
            a Vicon Nexus CSV export needs vicon_csv
          type: string
          enum: [optitrack_csv, c3d, trc, vicon_csv]
        window:
          description: >
            analysed time window [start, end] in s from the first sample, both ends included; or
            auto (docs/method.md#movement-onset): the movement's onset to its offset, where a
            marker's speed crosses a fraction of its peak ({auto: {marker, threshold, smooth,
            span}} sets them), written to cleaning.json
          type: [array, string, object]
          items: {type: number, minimum: 0}
          minItems: 2
          maxItems: 2
          pattern: "^auto$"
          additionalProperties: false
          required: [auto]
          properties:
            auto:
              type: [object, "null"]
              additionalProperties: false
              properties:
                marker:
                  description: a label of the recording (default the trial's hand marker)
                  type: string
                  minLength: 1
                threshold:
                  description: fraction of the peak speed (UE ADL database 3 %)
                  type: number
                  exclusiveMinimum: 0
                  exclusiveMaximum: 1
                smooth:
                  description: Hz, low-pass cut-off of the positions before differencing; null none
                  type: [number, "null"]
                  exclusiveMinimum: 0
                span:
                  description: whole (first to last frame above) or peak (the peak's sub-movement)
                  type: string
                  enum: [whole, peak]
        markers:
          description: >
            the model markers, in order: name -> the motion file's label (short form; the paper's
            six names el_in, el_out, el_tip, wr_th, wr_pi, hand have their bodies), or name ->
            {label, body, source, weight}. The elbow needs el_in and el_out, the wrist wr_th and
            wr_pi, the hand hand; any other marker is an extra one on its body
          type: object
          minProperties: 1
          propertyNames:
            pattern: "^[A-Za-z][A-Za-z0-9_]*$"
          additionalProperties:
            type: [string, object]
            minLength: 1
            additionalProperties: false
            required: [label]
            properties:
              label:
                description: the label in the motion file (source motion) or in the static trial (source static)
                $ref: "#/definitions/label"
              body:
                description: the body the marker sits on (required for a name other than the paper's six)
                type: string
                enum: [upper_arm, forearm, hand]
              source:
                description: >
                  motion: the label is tracked in the motion file; static: a landmark located in
                  the static trial and carried by its body's cluster (trials.<trial>.clusters)
                type: string
                enum: [motion, static]
                default: motion
              weight:
                description: the marker's weight in the marker fit and eq. 5 (0 leaves it out of both)
                type: number
                minimum: 0
                default: 1.0
        static:
          description: >
            a static calibration trial (CAST): the landmarks with source static are located in it
            relative to their body's cluster
          type: object
          additionalProperties: false
          required: [file, window]
          properties:
            file:
              description: the static recording, relative to the project root or absolute
              type: string
              minLength: 1
            format:
              description: file format; if absent, taken from the extension (as for the motion file)
              type: string
              enum: [optitrack_csv, c3d, trc, vicon_csv]
            window:
              description: the frames to average over [start, end] in s from the first sample
              type: array
              items: {type: number, minimum: 0}
              minItems: 2
              maxItems: 2
        clusters:
          description: per body, the labels of its rigid technical cluster (three or more), tracked in both trials
          type: object
          additionalProperties: false
          properties:
            upper_arm: {type: array, items: {$ref: "#/definitions/label"}, minItems: 3}
            forearm: {type: array, items: {$ref: "#/definitions/label"}, minItems: 3}
            hand: {type: array, items: {$ref: "#/definitions/label"}, minItems: 3}
        task:
          description: >
            the task's contact (docs/method.md#task-contact): with contact wheel a hand marker's
            model point stays on a circle (its path on a steering wheel) at every node 1..N of the marker
            fit and of every grid solve, measured or not
          type: object
          additionalProperties: false
          properties:
            contact:
              description: none (the paper) or wheel
              type: string
              enum: [none, wheel]
              default: none
            marker:
              description: the hand marker whose model point holds the rim
              type: string
              minLength: 1
              default: hand
            wheel:
              description: >
                the circle: centre (m, lab), axis (any length) and radius (m), or fit: a
                least-squares circle fit of the marker's path over the window. Absent: a fit
                when contact is wheel, else the trial has no wheel (the grid's contact lever
                skips it)
              type: [string, object]
              if: {type: string}
              then: {enum: [fit]}
              additionalProperties: false
              required: [centre, axis, radius]
              properties:
                centre: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
                axis: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
                radius: {type: number, exclusiveMinimum: 0}
            max_residual:
              description: the circle fit's largest RMS distance of the path from the circle (m)
              type: number
              exclusiveMinimum: 0
              default: 0.005
            min_arc_deg:
              description: the least arc (degrees) the path must span for the fit to determine a circle
              type: number
              exclusiveMinimum: 0
              default: 20.0
            hand_turn:
              description: >
                the plausible range of the hand's turn about the circle's axis per degree the
                marker travels along it (docs/method.md#task-contact): a hand on a rim turns with
                it (1); a path that only looks like an arc (a reach, a drink) does not. null: no
                check
              type: [array, "null"]
              items: {type: number}
              minItems: 2
              maxItems: 2
              default: [0.5, 1.5]
          default: {}
        personalise:
          description: where the arm's geometry comes from
          type: object
          additionalProperties: false
          properties:
            from:
              description: >
                first_frame: the motion window's first frame (the paper); static: the static
                trial's mean pose (then placed in the first frame by inverse kinematics)
              type: string
              enum: [first_frame, static]
              default: first_frame
            method:
              description: >
                landmarks (the paper): joint centres and axes from the landmark pairs of one frame;
                functional: joint centres and axes from the calibration stage (calibration.json,
                each joint by its calibration method), marker sites from the frame as the paper;
                optimised: the geometry (joint centres, axes, marker sites) estimated jointly
                with the poses of the calibration frames, a MAP estimate with the calibration
                stage's estimates as its prior (docs/method.md#optimised-personalisation)
              type: string
              enum: [landmarks, functional, optimised]
              default: landmarks
          default: {}
        calibration:
          description: >
            the calibration stage's frames and methods (docs/method.md#calibration); its results
            go to results/<trial>/calibration.json. The frames come from a calibration trial of
            the same session (file: the functional range-of-motion trial labs record), else from
            the static trial (source static) or from the motion window (source motion, the
            default without a file)
          type: object
          additionalProperties: false
          properties:
            file:
              description: the calibration recording (any supported format), relative to the project root or absolute
              type: string
              minLength: 1
            format:
              description: its file format; if absent, from the extension (as for the motion file)
              type: string
              enum: [optitrack_csv, c3d, trc, vicon_csv]
            window:
              description: >
                [start, end] s from the calibration recording's first sample, both ends included;
                absent: the whole recording (a calibration file), the static window (source
                static) or the trial's window (source motion)
              type: array
              items: {type: number, minimum: 0}
              minItems: 2
              maxItems: 2
            source:
              description: >
                where the calibration frames come from: calibration (the file; the default
                when a file is given), static (the static trial), motion (the motion window; the
                default without a file)
              type: string
              enum: [calibration, static, motion]
            frames:
              description: the most calibration frames used (evenly spread over the window; 10 or more)
              type: integer
              minimum: 10
              default: 150
            segments:
              description: >
                per body, further labels of markers rigid on it (technical markers: a cluster, a
                mid-shaft marker), tracked in the calibration recording: with the body's model
                markers they give the body's pose per frame for the functional methods
                (three or more non-collinear points)
              type: object
              additionalProperties: false
              properties:
                upper_arm: {type: array, items: {$ref: "#/definitions/label"}, minItems: 1, uniqueItems: true}
                forearm: {type: array, items: {$ref: "#/definitions/label"}, minItems: 1, uniqueItems: true}
                hand: {type: array, items: {$ref: "#/definitions/label"}, minItems: 1, uniqueItems: true}
            shoulder:
              description: the glenohumeral centre's calibration
              type: object
              additionalProperties: false
              properties:
                method:
                  description: >
                    labels (the centre the trial's shoulder entry gives: centroid or sphere fit),
                    functional (the centre about which the upper arm turns in the trunk's frame),
                    acromion (the acromion offset of Campbell et al. 2009 from the shoulder
                    labels' centroid), or fused (functional and acromion weighted by their
                    covariances; the acromion alone where the functional fit is undetermined)
                  type: string
                  enum: [labels, functional, acromion, fused]
                  default: labels
                max_sd:
                  description: >
                    the largest standard deviation (m) of a functional centre in its weakest
                    direction that is used alone; beyond it the centre is fused with the
                    acromion estimate (method functional) and a message gives the numbers
                  type: number
                  exclusiveMinimum: 0
                  default: 0.01
              default: {}
            elbow:
              description: the elbow's calibration
              type: object
              additionalProperties: false
              properties:
                method:
                  description: >
                    landmarks (the epicondyles' midpoint and line, the paper) or functional (the
                    centre and flexion axis from the relative motion of upper arm and forearm,
                    fused with the landmarks by their covariances)
                  type: string
                  enum: [landmarks, functional]
                  default: landmarks
              default: {}
            wrist:
              description: the wrist's calibration
              type: object
              additionalProperties: false
              properties:
                method:
                  description: >
                    landmarks (the styloids' midpoint and line, the paper) or functional (the
                    centre from the relative motion of forearm and hand, fused with the
                    landmarks by their covariances)
                  type: string
                  enum: [landmarks, functional]
                  default: landmarks
              default: {}
          default: {}
        shoulder:
          description: >
            the shoulder centre. A list of labels: their centroid, fixed in space (the paper's
            shoulder). Or an object (docs/method.md#moving-shoulder): labels, mode (fixed: the
            centre at the window's first frame; moving: the shoulder follows the centre s(t)
            frame by frame) and centre (centroid of the labels, or sphere_fit: the point fixed
            in the frame of the labels' cluster about which the elbow centre moves)
          type: [array, object]
          items: {$ref: "#/definitions/label"}
          minItems: 1
          additionalProperties: false
          required: [labels]
          properties:
            labels:
              description: the shoulder labels (for sphere_fit three or more markers of one rigid cluster)
              type: array
              items: {$ref: "#/definitions/label"}
              minItems: 1
            mode:
              description: >
                fixed (the paper: one point in space) or moving (a prescribed shoulder centre
                s(t), cleaned like a marker, entering IK, the guesses, every solve and the metrics)
              type: string
              enum: [fixed, moving]
              default: fixed
            centre:
              description: >
                centroid of the labels, or sphere_fit: a least-squares sphere fit of the elbow
                centre (epicondyle midpoint) in the labels' cluster frame over the whole recording,
                or calibrated: the calibration stage's centre (calibration.shoulder.method; the
                optimised personalisation's for method optimised), fixed in the labels' frame
                (their cluster, or their centroid for fewer than three labels) and carried by it
              type: string
              enum: [centroid, sphere_fit, calibrated]
              default: centroid
            frame:
              description: >
                sphere_fit only: cluster (the centre is fixed in the labels' cluster frame, moving
                with it) or lab (a point fixed in the lab about which the elbow centre moves: the
                effective pivot of a still trunk; the labels are then not used for the centre)
              type: string
              enum: [cluster, lab]
              default: cluster
            offset:
              description: >
                sphere_fit only: added to the fitted centre in the cluster's frame (m; the frame's
                axes are the lab's in the cluster's first complete frame of the recording)
              type: array
              items: {type: number}
              minItems: 3
              maxItems: 3
              default: [0.0, 0.0, 0.0]
            max_residual:
              description: "sphere_fit only: the largest RMS residual (m) of the sphere fit; a worse fit is an error"
              type: number
              exclusiveMinimum: 0
              default: 0.01
            min_spread_deg:
              description: >
                sphere_fit only: the least angular spread (degrees, standard deviation in the
                narrower direction) of the elbow centre about the fitted centre; less motion
                leaves the centre undetermined and is an error
              type: number
              exclusiveMinimum: 0
              default: 10.0
        shoulder_max_motion:
          description: >
            a fixed shoulder (shoulder.mode fixed, as in the paper): the largest distance (m) the
            shoulder centre may move from its first-frame position within the window before
            personalisation stops; null skips the check. Not used with shoulder.mode moving
          type: [number, "null"]
          exclusiveMinimum: 0
          default: 0.05
        vertical:
          description: the lab's up axis (gravity points the other way)
          type: string
          enum: ["+x", "-x", "+y", "-y", "+z", "-z"]
        forward:
          description: >
            the lab's forward axis (the subject faces it; docs/method.md#joint-angles), for the
            joint angles' thorax when the trial names no trunk markers; null: the horizontal lab
            axis nearest the mean direction from the shoulder to the wrist, written to angles.json
          type: [string, "null"]
          enum: ["+x", "-x", "+y", "-y", "+z", "-z", null]
        side:
          description: >
            the recorded arm; a left arm's joint angles and torques are mirrored to the right
            arm's conventions (Wu et al. 2005; docs/method.md#joint-angles)
          type: string
          enum: [right, left]
        thorax:
          description: >
            trunk markers for the joint angles' thorax (docs/method.md#joint-angles): ISB's
            landmarks IJ, C7, PX, T8 (each a label), or a lab's acromion markers right and left
            (a label or a list whose centroid is used) with an optional sternum label; absent:
            the lab's frame from vertical and forward
          type: object
          additionalProperties: false
          properties:
            IJ: {type: string, minLength: 1}
            C7: {type: string, minLength: 1}
            PX: {type: string, minLength: 1}
            T8: {type: string, minLength: 1}
            right:
              type: [string, array]
              minLength: 1
              minItems: 1
              items: {type: string, minLength: 1}
            left:
              type: [string, array]
              minLength: 1
              minItems: 1
              items: {type: string, minLength: 1}
            sternum: {type: string, minLength: 1}
        reference:
          description: >
            the lab's own joint angles to compare with (docs/method.md#the-labs-own-angles): a
            csv/tsv file with one header row, the columns mapped to armocap's angle names, and
            how its rows lie on the recording's clock
          type: object
          additionalProperties: false
          required: [file, columns, time]
          properties:
            file: {type: string, minLength: 1}
            format: {type: string, enum: [csv, tsv]}
            columns:
              description: armocap angle name (docs/method.md#joint-angles) -> the file's column
              type: object
              minProperties: 1
              additionalProperties: false
              properties:
                shoulder_plane_of_elevation: {type: string, minLength: 1}
                shoulder_elevation: {type: string, minLength: 1}
                shoulder_axial_rotation: {type: string, minLength: 1}
                shoulder_flexion: {type: string, minLength: 1}
                shoulder_abduction: {type: string, minLength: 1}
                shoulder_rotation: {type: string, minLength: 1}
                elbow_flexion: {type: string, minLength: 1}
                forearm_pronation: {type: string, minLength: 1}
                wrist_flexion: {type: string, minLength: 1}
                wrist_deviation: {type: string, minLength: 1}
            time:
              description: >
                a time column's name (s); {offset: s} with rate; {onset: label, threshold}, row 0
                at the label's movement onset; or {match: column, marker: label}, the file's speed
                column aligned with the label's speed by the lag of best correlation
              type: [string, object]
              minLength: 1
              additionalProperties: false
              properties:
                offset: {type: number}
                onset: {type: string, minLength: 1}
                threshold: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
                match: {type: string, minLength: 1}
                marker: {type: string, minLength: 1}
            rate:
              description: Hz, the file's rate (default the recording's)
              type: number
              exclusiveMinimum: 0
            zero:
              description: >
                the pose where the lab's angles are zero: anatomical (absent; armocap's own zero)
                or static, the static trial's posture (armocap's angles compared less its own in
                that posture: the model posed by IK of the static trial's mean markers; needs a
                static trial and a moving shoulder at the calibrated centre or the centroid)
              type: string
              enum: [anatomical, static]
        export:
          description: >
            files to write per result (docs/pipeline.md#exports): OpenSim's .mot (angles) and
            .sto (torques), a .trc of the model's markers, a .csv of the angle table; for the
            sources listed (ik, marker_fit, <objective>/<init>/n<k>), all of them when absent
          type: object
          additionalProperties: false
          properties:
            formats:
              type: array
              uniqueItems: true
              items: {type: string, enum: [mot, sto, trc, csv]}
              default: []
            sources:
              type: array
              uniqueItems: true
              items: {type: string, minLength: 1}
        subject:
          type: object
          additionalProperties: false
          required: [height, mass]
          properties:
            height:
              description: body height (m)
              type: number
              minimum: 0.5
              maximum: 2.5
            mass:
              description: body mass (kg)
              type: number
              minimum: 10
              maximum: 300
            lengths:
              description: >
                segment lengths the lab measured (m), checked against the model's
                (docs/method.md#segment-lengths): a number is the length between the joint
                centres; {length, from, to} names the points it was measured between (the joint
                centres shoulder, elbow, wrist; acromion, the shoulder labels' centroid; or a
                model marker, e.g. el_out for the lateral epicondyle)
              type: object
              additionalProperties: false
              properties:
                upper_arm: {$ref: "#/definitions/measured_length"}
                forearm: {$ref: "#/definitions/measured_length"}
                hand: {$ref: "#/definitions/measured_length"}
        hand_offset:
          description: rigid offset (m, lab frame) subtracted from the hand marker
          type: array
          items: {type: number}
          minItems: 3
          maxItems: 3
          default: [0.0, 0.0, 0.0]
        ablation:
          description: >
            whether the grid's ablation (grid.ablation) runs on this trial; false leaves the trial
            to the paper's grid and its own lever axes
          type: boolean
          default: true
        truth:
          description: optional ground-truth file (tab-separated; see config/README.md)
          type: string
          minLength: 1
        start:
          description: >
            this trial's start of the window (docs/method.md#at-rest-start), rest or free;
            absent: ocp.start
          type: string
          enum: [rest, free]
        cleaning:
          $ref: "#/definitions/cleaning_override"
  cleaning:
    $ref: "#/definitions/cleaning"
  calibration:
    description: >
      the calibration stage's checks and priors (docs/method.md#calibration), for every trial
    type: object
    additionalProperties: false
    properties:
      length_warn:
        description: >
          relative band around the anthropometric segment lengths (de Leva 1996, Drillis and
          Contini 1966; and a measured subject.lengths) outside which a segment length is
          reported with a warning
        type: number
        exclusiveMinimum: 0
        default: 0.15
      length_refuse:
        description: >
          the wider band outside which the calibration stops naming the segment, both lengths
          and subject.height (the personalisation of the paper's method keeps its own check, 45 %)
        type: number
        exclusiveMinimum: 0
        default: 0.45
      landmark_sd:
        description: >
          standard deviation (m, per direction) of a joint centre taken as a landmark midpoint,
          the prior the functional estimates are fused with
        type: number
        exclusiveMinimum: 0
        default: 0.008
      acromion_sd:
        description: >
          standard deviation (m, per direction) of the acromion offset's glenohumeral centre
          (Campbell et al. 2009 report 12 mm against MRI)
        type: number
        exclusiveMinimum: 0
        default: 0.012
      axis_sd_deg:
        description: standard deviation (deg) of a landmark axis' direction, the prior of the functional axes
        type: number
        exclusiveMinimum: 0
        default: 10.0
      marker_sd:
        description: >
          optimised personalisation: standard deviation (m) of a marker site about its prior
          position (its mean in the calibration frames' reference pose)
        type: number
        exclusiveMinimum: 0
        default: 0.02
      functional_bias:
        description: >
          a functional (SCoRE) centre's standard deviation is raised to at least this multiple
          of its fit's RMS residual (m) in every direction before it is fused: soft-tissue
          artefact that follows the motion biases the centre by about the fit's misfit, beyond
          its own (random) standard deviation, which stays on record (docs/benchmarks.md#the-benchmark-set)
        type: number
        minimum: 0
        default: 1.0
    default: {}
  sta:
    type: object
    additionalProperties: false
    properties:
      pairs:
        description: >
          marker pairs on one rigid segment whose distance should be constant (Table 1); a pair
          naming a marker that a trial does not have is left out for that trial, with a note in its log
        type: array
        minItems: 1
        items:
          type: object
          additionalProperties: false
          required: [a, b]
          properties:
            a: {type: string, minLength: 1}
            b: {type: string, minLength: 1}
            name: {type: string}
        default:
          - {a: el_in, b: el_out, name: "Lateral/medial epicondyl"}
          - {a: el_tip, b: wr_pi, name: "elbow tip/ulnar styloid"}
          - {a: el_tip, b: wr_th, name: "elbow tip/radial styloid"}
          - {a: wr_pi, b: wr_th, name: "ulnar/radial styloid"}
    default: {}
  mechanics_checks:
    description: >
      verification of the integrator on each personalised arm (rule verify_mechanics): free motion
      without gravity, the same start with gravity (at h/2), and a step-size study from h down to h/16
    type: object
    additionalProperties: false
    properties:
      seed:
        description: seed of the random initial joint rates (standard normal, rad/s)
        type: integer
        minimum: 0
        default: 0
      duration:
        description: length of the free-motion runs (s)
        type: number
        exclusiveMinimum: 0
        default: 10.0
      h:
        description: time step of the free-motion run and the coarsest step of the study (s)
        type: number
        exclusiveMinimum: 0
        maximum: 0.1
        default: 0.01
    default: {}
  compile:
    description: >
      the per-stage Functions of every NLP (constraints, their Jacobians and Hessians) compiled to
      C once per trial by the rule stages (docs/pipeline.md#compiled-stages). They give the same
      values bit for bit as CasADi's interpreter, so the results do not depend on this section;
      only the time does
    type: object
    additionalProperties: false
    properties:
      enabled:
        description: >
          auto (default): compile when a C compiler is found, else interpret (the stage record
          and the log say why); true: compile or stop with an error; false: interpret
        type: [string, boolean]
        enum: [auto, true, false]
        default: auto
      compiler:
        description: the C compiler command; null (default) takes $CC, else cc, else gcc
        type: [string, "null"]
        default: null
      flags:
        description: >
          the compiler's optimisation flags (armocap always adds -fPIC -shared
          -ffp-contract=off, the last so that no fused multiply-add changes a bit)
        type: string
        default: "-Og"
    default: {}
  ocp:
    description: the optimal control problems (paper section 3.2)
    type: object
    additionalProperties: false
    properties:
      epsilon_slack:
        description: delta in eps = (1 + delta) x the marker fit's residual; 0 collapses the feasible set
        type: number
        minimum: 0
        default: 0.05
      epsilon_rule:
        description: how eps shrinks at reduced rates (see docs/method.md#epsilon)
        type: string
        enum: [included_residual, proportional]
        default: included_residual
      u_bound:
        description: bound on every per-step rotation parameter |u_i| (Cayley parameter); null for none
        type: [number, "null"]
        exclusiveMinimum: 0
        default: 0.25
      tau_bound:
        description: bound on every joint torque component (N m); null for none
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      check_tolerance:
        description: largest |g(q)| and |eq. 2| residual (N m s) a solution may have to count as a success
        type: number
        exclusiveMinimum: 0
        default: 1.0e-8
      start:
        description: >
          the start of every trial's window (docs/method.md#at-rest-start): rest (the paper: eq. 3,
          the arm at rest at the first node, relative to a moving shoulder) or free (the start
          momentum is a decision variable, eq. 3 is not imposed); trials.<trial>.start overrides it
        type: string
        enum: [rest, free]
        default: rest
      horizon:
        description: >
          windowed horizons for long recordings (docs/method.md#windowed-horizons): a window of
          more than max_nodes nodes is split into overlapping horizons of at most max_nodes
          nodes, neighbours sharing at least overlap nodes, each fitted and solved as its own job
          (its start free, its epsilon from its own marker fit) and stitched at the middle of each
          overlap; null (the default): one horizon, whatever the length
        type: [object, "null"]
        additionalProperties: false
        required: [max_nodes, overlap]
        properties:
          max_nodes:
            description: the most nodes (samples) of one horizon
            type: integer
            minimum: 20
          overlap:
            description: >
              the fewest nodes two neighbouring horizons share (at most max_nodes / 2; at least
              twice the largest grid rate keeps every kept node before a window's last included one)
            type: integer
            minimum: 2
        default: null
      weights:
        description: >
          the markers' weights in the marker fit and eq. 5 of the trials' own grid
          (docs/method.md#marker-weights): uniform (each marker's configured weight, 1 by default:
          the paper), sta (each marker's weight from its residual variance in a uniform-weight
          marker fit), or a mapping marker -> weight >= 0 (markers not named keep their weight)
        type: [string, object]
        if: {type: string}
        then: {enum: [uniform, sta]}
        minProperties: 1
        additionalProperties: {type: number, minimum: 0}
        default: uniform
    default: {}
  solver:
    description: the NLP solver and the budget of every solve
    type: object
    additionalProperties: false
    properties:
      name:
        type: string
        enum: [ipopt, sqpmethod]
        default: ipopt
      max_iter:
        description: iteration budget; a solve that hits it is recorded as failed
        type: integer
        minimum: 1
        default: 1000
      max_wall_time:
        description: >
          wall-time budget per solve (s); a solve that hits it is recorded as failed. null
          (default): no wall-time budget, the iteration budget max_iter alone ends a solve, so
          that no status depends on the machine's speed or load
        type: [number, "null"]
        exclusiveMinimum: 0
        default: null
      ipopt:
        description: >-
          IPOPT's own options, passed through (e.g. linear_solver, mu_strategy); the three below
          have armocap's defaults
        type: object
        additionalProperties: true   # IPOPT's own options, checked by IPOPT when the solver is built
        properties:
          tol:
            description: IPOPT's convergence tolerance
            type: number
            exclusiveMinimum: 0
            default: 1.0e-8
          constr_viol_tol:
            description: >-
              IPOPT's constraint tolerance; tighter than its 1e-4 so that a converged solve
              passes the re-check |g|, |eq. 2| <= ocp.check_tolerance
            type: number
            exclusiveMinimum: 0
            default: 1.0e-10
          mumps_pivot_order:
            description: >-
              MUMPS's fill-reducing ordering (its ICNTL(7)); armocap's default 2 (approximate
              minimum fill) factorises the KKT systems of long trials in half the time of MUMPS's
              automatic choice (7) at the same iterations (docs/benchmarks.md#solves-and-scaling)
            type: integer
            enum: [0, 1, 2, 3, 4, 5, 6, 7]
            default: 2
        default: {}
      sqpmethod:
        description: >-
          CasADi sqpmethod's own options, passed through (e.g. qpsol, tol_pr, tol_du), and
          armocap's three keys that shape its QPs (eq5_multiplier_floor, hessian_shift,
          lift_residual_sum; see docs/method.md#solvers)
        type: object
        additionalProperties: true   # CasADi's own options, checked by CasADi when the solver is built
        properties:
          qpsol:
            description: >-
              the QP solver; qrqp (active set on the exact KKT system) copes with the indefinite
              Hessian whose reduced Hessian is positive definite; CasADi's qpoases is dense here
            type: string
            default: qrqp
          tol_pr:
            description: primal tolerance (absolute, |g| in the NLP's units); CasADi's 1e-6 is looser than the re-check
            type: number
            exclusiveMinimum: 0
            default: 1.0e-10
          tol_du:
            description: dual tolerance (absolute)
            type: number
            exclusiveMinimum: 0
            default: 1.0e-6
          max_iter_ls:
            description: backtracking line-search steps; CasADi's 3 diverge on the reduced-rate guesses
            type: integer
            minimum: 0
            default: 12
          eq5_multiplier_floor:
            description: >-
              in the SQP's Hessian only, the eq. 5 multiplier is taken as at least this
              (0: the exact Hessian); gives feasible's QPs the curvature they otherwise lack
            type: number
            minimum: 0
            default: 1.0
          hessian_shift:
            description: a multiple of the identity added to the SQP's Hessian (0 for none)
            type: number
            minimum: 0
            default: 1.0e-8
          lift_residual_sum:
            description: >-
              write eq. 5 through running sums (N extra variables) so that the QP's Jacobian has
              no dense row; without it qrqp's QR factors fill in and every QP takes seconds
            type: boolean
            default: true
        default: {}
    default: {}
  grid:
    description: the objective x initial guess x rate grid of solves (78 in the paper)
    type: object
    additionalProperties: false
    properties:
      objectives:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [feasible, min_torque, min_torque_change]}
        default: [feasible, min_torque, min_torque_change]
      inits:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [constant, linear]}
        default: [constant, linear]
      rates:
        description: every n-th measurement enters eq. 5 (n = 1 is the full rate)
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: integer, minimum: 1}
        default: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13]
      contact:
        description: >
          lever axis crossed with the whole grid: the task contact values to solve (none, wheel);
          absent: each trial's own task.contact only. Trials without a wheel skip wheel
        $ref: "#/definitions/contact_axis"
      weights:
        description: >
          lever axis crossed with the whole grid: the marker weightings to solve (uniform, sta);
          absent: ocp.weights only
        $ref: "#/definitions/weights_axis"
      marker_sets:
        description: >
          lever axis crossed with the whole grid: named marker subsets (name -> the trial's
          markers that enter the fits, or all), each with its own marker fit and epsilon;
          absent: all of each trial's markers only
        $ref: "#/definitions/marker_sets"
      ablation:
        description: >
          a small ablation beside the grid (docs/method.md#levers): each lever value alone and,
          with together, the first of each together, at these objectives x inits and every
          rate. Absent or null: none (null switches off an ablation an earlier config file asks for)
        type: [object, "null"]
        additionalProperties: false
        properties:
          objectives:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: string, enum: [feasible, min_torque, min_torque_change]}
            default: [min_torque_change]
          inits:
            type: array
            minItems: 1
            uniqueItems: true
            items: {type: string, enum: [constant, linear]}
            default: [linear]
          contact: {$ref: "#/definitions/contact_axis"}
          weights: {$ref: "#/definitions/weights_axis"}
          marker_sets: {$ref: "#/definitions/marker_sets"}
          together:
            description: also solve the first value of every lever together
            type: boolean
            default: true
    default: {}
  benchmark:
    description: >
      a benchmark set of synthetic trials with a kinematic truth (docs/benchmarks.md#the-benchmark-set):
      each case of the seeded set solved once per personalisation method as the trial
      <case>-<method>, their recordings written by the rule benchmark_data, the set's tables and
      figures by the rule benchmark (results/benchmark/). Absent or null: none
    type: [object, "null"]
    additionalProperties: false
    properties:
      seed:
        description: the seed of the set's draw (armocap.synth.benchmark)
        type: integer
        minimum: 0
        default: 2024
      n:
        description: the number of drawn cases (case01 .. case<n>)
        type: integer
        minimum: 1
        default: 16
      controls:
        description: the artefact-free controls to add
        type: array
        uniqueItems: true
        items: {type: string, enum: [control_exact, control_anatomy]}
        default: [control_exact, control_anatomy]
      cases:
        description: only these cases (e.g. case01, control_exact), for a quick look; absent or null all
        type: [array, "null"]
        minItems: 1
        uniqueItems: true
        items: {type: string, pattern: "^(control_exact|control_anatomy|case[0-9]+)$"}
      methods:
        description: the personalisation methods compared (each a trial per case)
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: string, enum: [landmarks, functional, optimised]}
        default: [landmarks, functional, optimised]
      calibration:
        description: >
          every benchmark trial's calibration entry (trials.<trial>.calibration without file and
          format, which are the case's calibration trial)
        type: object
        default:
          segments:
            upper_arm: [RUpperArm]
            hand: ["Hand:Marker1", "Hand:Marker2", "Hand:Marker3"]
          shoulder: {method: fused}
          elbow: {method: functional}
          wrist: {method: functional}
      ablation:
        description: the methods whose trials run the grid's ablation (grid.ablation)
        type: array
        uniqueItems: true
        items: {type: string, enum: [landmarks, functional, optimised]}
        default: [optimised]
      mass:
        description: every case's body mass (kg; the generator has no mass)
        type: number
        minimum: 10
        maximum: 300
        default: 75.0
      data:
        description: where the rule benchmark_data writes the cases' files
        type: string
        minLength: 1
        default: results/benchmark/data
      start:
        description: >
          the benchmark trials' start of the window (trials.<trial>.start): auto (free for the
          cases whose window opens during the movement, rest for the others), rest or free
        type: string
        enum: [auto, rest, free]
        default: auto
      low_rate:
        description: the reduced rate n the goals and the levers' verdicts are judged at
        type: integer
        minimum: 1
        default: 12
required: [trials]
