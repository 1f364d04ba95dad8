# Every path the suite uses. Relative paths resolve against the project root (the folder that
# holds conf/), never against the current working directory.
root_dir: ${hydra:runtime.cwd}
# Real data (CMU BVH, AMASS, VIBE databases, SMPL files). Override with MEVA_DATA_ROOT.
data_dir: ${oc.env:MEVA_DATA_ROOT,${paths.root_dir}/../shared/data}
# Run store: runs/<stage>/<key>/ (git-ignored).
runs_dir: ${paths.root_dir}/runs
# Generated corpora and converted clips, keyed by content (git-ignored).
cache_dir: ${paths.root_dir}/cache
# Hydra's own per-invocation logs.
output_dir: ${paths.root_dir}/outputs
