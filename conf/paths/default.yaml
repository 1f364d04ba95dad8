# Every path the suite uses. The project root defaults to the working directory (start
# `python src/run.py` from the project root) and can be pinned with MEVA_ROOT. It is not taken
# from Hydra's runtime: sweep folders are resolved before Hydra's runtime config exists.
root_dir: ${oc.env:MEVA_ROOT,.}
# Real data (CMU BVH, AMASS, VIBE databases, SMPL files). Override with MEVA_DATA_ROOT.
data_dir: ${oc.env:MEVA_DATA_ROOT,${paths.root_dir}/../shared/data}
# Run store: runs/<stage>/<key>/ (git-ignored).
runs_dir: ${paths.root_dir}/runs
# Generated corpora and converted clips, keyed by content (git-ignored).
cache_dir: ${paths.root_dir}/cache
# Hydra's own per-invocation logs.
output_dir: ${paths.root_dir}/outputs
