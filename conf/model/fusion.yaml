# JRMOT's fusion MLP: three fully connected layers on [f2D, f3D], unit-length embedding,
# FaceNet triplet loss with semi-hard negatives.
_target_: jrmot_train.modules.fusion.FusionModule
net:
  dim_2d: 0  # set from the data (the re-id feature size)
  dim_3d: 0  # set from the data (F-PointNet's feature_dim)
  hidden: [512, 256]
  out_dim: null  # residual 'inputs' embeds in dim_2d + dim_3d dims; 128 with residual 'none'
  dropout: 0.1
  # deviation: standardise each input dimension (running training statistics), then L2-normalise
  # each input; raw post-ReLU features start the MLP near a collapsed embedding
  input_norm: standardize_l2  # none | l2 | standardize_l2
  # deviation: the embedding starts at the L2-normalised [f2D, 0 * f3D] and the MLP (last layer
  # zero at init) learns a correction; the plain MLP (residual: none, out_dim: 128) fell below
  # the re-id alone on held-out data with ~50 training identities (docs/models_3d.md)
  residual: inputs  # none | inputs
  init_3d_gain: 0.0  # the skip path's starting weight on f3D (learnable)
  weights: null
optimizer:
  _target_: torch.optim.Adam
  _partial_: true
  lr: 1.0e-4
  weight_decay: 1.0e-5
scheduler: null
loss:
  margin: 0.2  # FaceNet (tf-addons' TripletSemiHardLoss defaults to 1.0)
  squared: true  # FaceNet compares squared Euclidean distances
export_name: fusion
