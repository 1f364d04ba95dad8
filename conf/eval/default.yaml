# The evaluation protocol (see meva.evaluation.protocol); filled by the evaluation stage.
joint_set: common14
window: 90
overlap: 10
seam: cut
use_valid_mask: true
post_filter: none
