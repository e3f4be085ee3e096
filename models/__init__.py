"""Pure nn.Modules: detector wrappers, Aligned-ReID, F-PointNet, the fusion MLP, and their losses.

The Python API of a trained system (README "Python API")::

    from models import Pipeline, load_bundle
    bundle = load_bundle("bundle")                      # checksummed; bundle.model(name)
    pipeline = Pipeline.from_bundle("bundle", calibration="data/sample_jrdb/calibration")
    tracks = pipeline.step(frame)                       # SensorFrame -> TrackSet
"""

from models.bundle import Bundle, BundleError, load_bundle
from models.pipeline import Pipeline

__all__ = ["Bundle", "BundleError", "Pipeline", "load_bundle"]
