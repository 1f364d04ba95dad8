# Procedural human motion (meva.motion.synthetic.synthetic_corpus); every key but `name` is passed
# to it. Subjects are drawn from (seed, split), so train/val/test never share a subject; the same
# seed gives identical clips. See docs/synthetic.md.
name: synthetic
seed: 0
# Synthetic performers per split (each has its own body shape, speeds, posture, handedness).
subjects_per_split:
  train: 24
  val: 4
  test: 4
clips_per_subject: 4
# Length of every clip (30 fps); a clip strings together several action segments.
seconds: 10.0
# Cross-fade between consecutive actions (joint angles, pelvis, root commands); starting and
# stopping locomotion takes longer (at most 2.5 m/s²).
transition_seconds: 0.5
# Action families to draw from; null = all of them: walk, run, jump, turn, wave, squat, kick,
# sit_stand, reach, side_step, arm_circles, idle.
actions: null
