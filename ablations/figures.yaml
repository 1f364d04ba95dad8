# The paper's figures rebuilt from eval artifacts (MEVA_REFERENCE Appendix B, last paragraph).
# python src/report.py tables=none figures=all
figures:
  - id: supp_fig1_accel_seams
    kind: accel_over_time
    title: Supplementary Fig. 1 — acceleration error over time, window seams marked
    caption: >-
      Per-frame acceleration error of MEVA on the longest in-the-wild test sequence with
      non-overlapping windows (the paper's supplement: dashed lines are the window seams, where the
      error spikes) and with the original code's overlapping windows cut mid-overlap.
    test_set: {synthetic: wild, vibe_db: 3dpw}
    seed: 0
    rows:
      - id: meva_paper_windows
        label: MEVA, non-overlapping windows (paper)
        overrides: ["eval=nonoverlapping"]
      - id: meva_cut
        label: MEVA, overlap 10, cut mid-overlap (original code)
        overrides: ["eval=overlap10"]
  - id: fig4_coarse_fine
    kind: coarse_vs_fine
    title: Fig. 4 — coarse VME motion and refined MRR motion
    caption: >-
      One joint's pelvis-relative trajectory on the longest in-the-wild test sequence: the
      ground truth, MEVA's coarse motion decoded by the VAE (VME) and the motion after the
      residual refinement (MRR), with their per-frame acceleration errors.
    test_set: {synthetic: wild, vibe_db: 3dpw}
    seed: 0
    joint: rwrist
    rows:
      - id: meva
        label: MEVA
        overrides: []
  - id: fig4_coarse_fine_vae_encoder
    kind: coarse_vs_fine
    title: Fig. 4 (not in the paper) — coarse and refined motion, code from the VAE encoder
    caption: >-
      As Fig. 4, for MEVA whose motion code is the frozen VAE encoder's μ of per-frame coarse poses
      (+ablation=vae_encoder_code, issue #20): the coarse VME motion follows the trajectory inside
      each window instead of holding one pose.
    test_set: {synthetic: wild, vibe_db: 3dpw}
    seed: 0
    joint: rwrist
    rows:
      - id: meva_vae_encoder_code
        label: MEVA, code from the VAE encoder
        overrides: ["+ablation=vae_encoder_code"]
  - id: fig4_coarse_fine_code_projection
    kind: coarse_vs_fine
    title: Fig. 4 (not in the paper) — coarse and refined motion, code projected onto the decoder
    caption: >-
      As Fig. 4, for MEVA whose motion code starts as the frozen VAE encoder's μ of per-frame
      coarse poses and is then refined until the decoded window's joints fit those poses'
      (+ablation=code_projection with the projection in training too, G1, issue #20): the coarse
      VME motion follows the trajectory inside each window.
    test_set: {synthetic: wild, vibe_db: 3dpw}
    seed: 0
    joint: rwrist
    rows:
      - id: meva_code_projection
        label: MEVA, code projected onto the decoder
        # G1, the model this figure was drawn from (the ablation now trains with 0 steps, #29).
        overrides: ["+ablation=code_projection", "model.code_projection.train_steps=20"]
