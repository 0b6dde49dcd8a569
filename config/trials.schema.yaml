$schema: "http://json-schema.org/draft-07/schema#"
description: >
  One row of the trial sheet (config key trial_sheet; a tab-separated file with a header row).
  Each row becomes the config entry trials.<trial>, built on trial_defaults (and side_defaults
  for its side), and is then checked by config/schema.yaml as any trial is. An empty cell means
  "not given". Besides the columns below, a column whose name is a config path inside a trial
  entry (cleaning.max_gap, personalise.method, start, truth, ...) sets that key; its cells are
  read as YAML scalars (numbers, true/false, [a, b] lists) unless the key is a string.
type: object
additionalProperties: false
required: [trial, file]
properties:
  trial:
    description: the trial's id (unique in the sheet and not among the config's trials)
    type: string
    pattern: "^[A-Za-z0-9_-]+$"
  file:
    description: the recording (trials.<trial>.file)
    type: string
    minLength: 1
  format:
    description: its format (trials.<trial>.format)
    type: string
  window_start:
    description: the window's start, s (trials.<trial>.window[0]); given with window_end
    type: number
    minimum: 0
  window_end:
    description: the window's end, s (trials.<trial>.window[1]); given with window_start
    type: number
    minimum: 0
  subject:
    description: the subject's id, a key of subjects (trials.<trial>.subject)
    type: string
    pattern: "^[A-Za-z0-9_-]+$"
  side:
    description: the arm, right or left; side_defaults.<side> is merged over trial_defaults
    type: string
    enum: [right, left]
  static:
    description: >
      the static trial's file (trials.<trial>.static.file); its format and window come from
      trial_defaults.static, side_defaults or the subject's static
    type: string
    minLength: 1
patternProperties:
  # a config path inside a trial entry, e.g. cleaning.max_gap
  "^[a-z_]+(\\.[A-Za-z0-9_]+)*$": {}
