"""F-PointNet on a frame's 2D boxes: boxes back in the caller frame, empty frustums flagged."""

import numpy as np
import torch

from models.fpointnet import build_fpointnet
from models.fpointnet.inference import fpointnet_on_boxes
from tests.test_frustum_dataset import synthetic_frame
from tracking.geometry.frustum import extract_frustum, rotate_boxes_z


def test_boxes_in_the_caller_frame_match_a_frustum_by_frustum_run():
    frame = synthetic_frame(np.random.default_rng(5))
    boxes2d = np.vstack([frame.boxes2d, [[10.0, 0.0, 20.0, 3.0]]])  # the last one sees no point
    torch.manual_seed(0)
    model = build_fpointnet(["pedestrian"], [[0.6, 0.5, 1.7]], num_object_points=32, width=0.25)
    model.eval()
    res = fpointnet_on_boxes(model, frame.camera, frame.points, boxes2d, np.zeros(5, int), 64,
                             np.random.default_rng(1))  # fmt: skip
    assert res.valid.tolist() == [True, True, True, True, False]
    assert (res.boxes3d[4] == 0).all() and (res.features[4] == 0).all()
    rng = np.random.default_rng(1)
    for k in range(4):
        fr = extract_frustum(frame.camera, frame.points, boxes2d[k], 64, rng, 5)
        with torch.no_grad():
            out = model(torch.from_numpy(fr.points[None].astype(np.float32)), torch.ones(1, 1))
            box, score = model.decode(out)
        expected = rotate_boxes_z(box.double().numpy(), fr.angle)[0]
        np.testing.assert_allclose(res.boxes3d[k], expected, atol=1e-5)
        np.testing.assert_allclose(res.features[k], out.feature[0].numpy(), atol=1e-5)
        assert abs(res.scores[k] - float(score[0])) < 1e-6
