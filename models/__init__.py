"""Pure nn.Modules: detector wrappers, Aligned-ReID, F-PointNet, the fusion MLP, and their losses."""
