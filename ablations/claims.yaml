# The paper's claims as comparisons of table rows (meva.report.claims; docs/report.md, "Claims").
# python src/report.py writes reports/claims.md and .csv: per claim and corpus, the paper's values
# (the table specs' paper numbers), ours (mean ± std, n), the paired per-seed quantity with its
# 95 % interval, and the verdict (holds / fails / inconclusive / not run) by one rule.
#
# A part: row vs than on one metric of one dataset of one table. Every metric is an error (lower
# is better). direction lower: row − than < −size; not_higher: row − than < margin ("equal or
# better"); scale relative: the quantity is 100 · (row / than − 1), sizes and margins in %.
# A part with `minus` compares two effects (a contrast). A claim holds only when every part does.
claims:
  # Table 1
  - id: vae_reconstructs_unseen_motion
    statement: >-
      The motion VAE reconstructs unseen motion: on held-out motion its MPJPE and PA-MPJPE are
      below those of a reconstruction that keeps each window's mean pose and drops its motion
      (the static oracle, our reference row).
    cite: Table 1 (the paper reports the VAE's errors on unseen 3DPW motion; the static-oracle
      baseline is ours, the paper has none)
    table: table1_vae_reconstruction
    dataset: test
    parts:
      - {metrics: [mpjpe, pa_mpjpe], row: motion_vae, than: static_oracle, direction: lower}

  # Table 2 and the text's headline number
  - id: meva_smoother_than_vibe
    statement: >-
      MEVA's ACC-ERR on 3DPW is at least 50 % below VIBE's (both w/o H3.6M SMPL), at equal or
      better MPJPE (equal: at most 2 % worse).
    cite: Table 2, 3DPW columns, the fair comparison (both w/o H3.6M SMPL); ACC-ERR 11.6 against
      25.4 is −54 %, MPJPE 86.9 against 91.9
    table: table2_sota
    dataset: 3dpw
    parts:
      - {metric: accel_error, row: meva, than: vibe, direction: lower, scale: relative, size: 50}
      - {metric: mpjpe, row: meva, than: vibe, direction: not_higher, scale: relative, margin: 2}
  - id: meva_beats_vibe_3dpw
    statement: MEVA beats VIBE (both w/o H3.6M SMPL) on 3DPW on MPJPE, PA-MPJPE and ACC-ERR.
    cite: Table 2, 3DPW columns
    table: table2_sota
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: vibe, direction: lower}
  - id: meva_beats_vibe_mpi_inf_3dhp
    statement: >-
      MEVA beats VIBE (both w/o H3.6M SMPL) on MPI-INF-3DHP on MPJPE, PA-MPJPE and ACC-ERR.
    cite: Table 2, MPI-INF-3DHP columns
    table: table2_sota
    dataset: mpi_inf_3dhp
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: vibe, direction: lower}
  - id: meva_beats_vibe_h36m
    statement: MEVA beats VIBE (both w/o H3.6M SMPL) on H3.6M on MPJPE, PA-MPJPE and ACC-ERR.
    cite: Table 2, H3.6M columns
    table: table2_sota
    dataset: h36m
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: vibe, direction: lower}

  # Table 3
  - id: rr_makes_vae_usable
    statement: >-
      RR is what makes the VAE usable on camera-frame roots: adding random root rotation lowers
      the held-out MPJPE, both without other augmentation (RR vs No Aug) and on top of FR + LR
      (FR + LR + RR vs FR + LR).
    cite: Table 3 (3DPW test column; the rows without RR have MPJPE above 170 mm, with RR below
      120 mm)
    table: table3_vae_augmentation
    dataset: test
    parts:
      - {metric: mpjpe, row: rr, than: no_aug, direction: lower}
      - {metric: mpjpe, row: fr_lr_rr, than: fr_lr, direction: lower}
  - id: full_augmentation_best
    statement: >-
      FR + LR + RR is the best augmentation: its VAE has the lowest held-out MPJPE, PA-MPJPE and
      ACC-ERR of the four.
    cite: Table 3 (3DPW test column)
    table: table3_vae_augmentation
    dataset: test
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: fr_lr_rr, than: no_aug, direction: lower}
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: fr_lr_rr, than: rr, direction: lower}
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: fr_lr_rr, than: fr_lr, direction: lower}

  # Table 4 and supplementary Table 3
  - id: mrr_helps
    statement: >-
      MEVA beats VME-only (MEVA without the motion residual regressor) on MPJPE, PA-MPJPE and
      ACC-ERR.
    cite: Table 4 (MEVA-VME only); supp. Table 3 (MEVA w/o MRR, the same row)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: vme_only, direction: lower}
  - id: pretrained_vae_helps
    statement: >-
      The pretrained VAE helps: MEVA beats MEVA whose VAE decoder is trained from scratch on
      MPJPE, PA-MPJPE and ACC-ERR.
    cite: Table 4 (MEVA-without using pretrained VAE)
    table: table4_meva_ablation
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: no_pretrained_vae,
         direction: lower}
  - id: ste_helps
    statement: >-
      The STE helps: MEVA beats MEVA w/o STE on MPJPE, PA-MPJPE and ACC-ERR.
    cite: supp. Table 3 (MEVA w/o STE)
    table: supp_table3_components
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva, than: no_ste, direction: lower}

  # Supplementary Table 1
  - id: average_filter_helps_vibe_more
    statement: >-
      The average filter lowers both models' ACC-ERR, and helps VIBE more than MEVA (a larger
      relative reduction).
    cite: supp. Table 1 (VIBE 25.4 → 13.5, −47 %; MEVA 11.6 → 8.2, −29 %)
    table: supp_table1_average_filter
    dataset: 3dpw
    parts:
      - {metric: accel_error, row: vibe_filter, than: vibe, direction: lower}
      - {metric: accel_error, row: meva_filter, than: meva, direction: lower}
      - metric: accel_error
        row: vibe_filter
        than: vibe
        minus: {row: meva_filter, than: meva}
        direction: lower
        scale: relative
  - id: meva_smoother_than_filtered_vibe
    statement: MEVA without a filter has a lower ACC-ERR than VIBE with the average filter.
    cite: supp. Table 1 (MEVA 11.6 against VIBE + Average Filtering 13.5)
    table: supp_table1_average_filter
    dataset: 3dpw
    parts:
      - {metric: accel_error, row: meva, than: vibe_filter, direction: lower}

  # Supplementary Table 2
  - id: long_window_helps_vibe
    statement: >-
      90-frame windows help VIBE: VIBE-90 beats VIBE-16 on MPJPE, PA-MPJPE and ACC-ERR.
    cite: supp. Table 2 (VIBE + 16 frames vs + 90 frames)
    table: supp_table2_window
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: vibe_90, than: vibe_16, direction: lower}
  - id: meva_beats_vibe_90
    statement: >-
      The longer window alone does not close the gap: MEVA beats VIBE-90 on MPJPE, PA-MPJPE and
      ACC-ERR (MEVA's window is its VAE's, 90 frames at the paper's sizes).
    cite: supp. Table 2 (VIBE + 90 frames vs MEVA + 90 frames)
    table: supp_table2_window
    dataset: 3dpw
    parts:
      - {metrics: [mpjpe, pa_mpjpe, accel_error], row: meva_90, than: vibe_90, direction: lower}
