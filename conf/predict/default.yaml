# stage=predict (docs/predict.md): run the experiment's trained video model on a sequence you bring.
#   python src/run.py stage=predict predict.input=path/to/features.npz
# The input: a features .npz, a VIBE-format database without labels (.pt/.pkl/.joblib) or a
# folder of OpenPose JSON files. Required.
input: null
# The input's frame rate (frames/s); null = the file's own `fps`, else the model's (logged).
fps: null
# OpenPose joint set: auto (18 → coco18; 25 → body25 or body25b by where joint 8 lies) | body25 |
# body25b | coco18.
keypoint_format: auto
# Longest run of missing OpenPose frames (frames) filled by interpolation; a longer gap is refused.
max_gap: 10
# Side of the square crop box around the keypoints / a database's bbox (VIBE: 1.2).
bbox_scale: 1.2
# Image size [W, H] in pixels when the input does not say (OpenPose JSON, VIBE databases); needed
# for orig_cam and the image-camera transl. null = unknown.
image_size: null
# Focal length (pixels) of the image camera that `transl` and the BVH root translation assume;
# null = the image diagonal. Without boxes and image size: the crop camera (5000 px on 224).
focal_length_px: null
# Windows: the model's W overlapping by this many frames, cut mid-overlap (the original code's;
# a 90-frame model needs a tenth of the windows of the evaluation's shared stride of 8); null =
# the evaluation protocol's windows (eval=...). The rotation post-filter comes from eval either way.
overlap: 10
# Outputs besides <name>.npz: the BVH, the animated preview + montage, VIBE's output pickle.
bvh: true
preview: true
preview_max_frames: 300
vibe_pickle: false
