# @package _global_
# The paper's average filter q_t <- slerp(q_t, q_{t+1}, 0.5) at evaluation (supp. Table 1).
# python src/run.py +ablation=slerp_filter
eval:
  post_filter: average
tags: [ablation, slerp_filter]
