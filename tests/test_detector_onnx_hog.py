"""The onnx backend (decoding, letterbox mapping, class filter, NMS) with a tiny model exported by
torch.onnx in both YOLO output layouts, and the hog backend on a synthetic frame."""

import numpy as np
import pytest
import torch

from common.camera import DEFAULT_CAMERA
from common.synthetic import synthetic_scene
from services.detector.backends import make_backend
from services.detector.backends.onnx import decode, letterbox

# rows (input pixels of a 320x320 letterbox): cx, cy, w, h, objectness, person score, other-class score
ROWS = np.array(
    [
        [100.0, 140.0, 40.0, 100.0, 0.9, 0.95, 0.05],  # person A
        [102.0, 141.0, 40.0, 100.0, 0.8, 0.90, 0.05],  # duplicate of A: suppressed by NMS
        [250.0, 160.0, 30.0, 80.0, 0.9, 0.10, 0.95],  # another class: filtered out
        [200.0, 200.0, 20.0, 60.0, 0.1, 0.90, 0.00],  # low objectness: filtered out
        [220.0, 120.0, 30.0, 90.0, 0.7, 0.80, 0.10],  # person B
    ]
    + [[10.0 * i, 10.0, 5.0, 5.0, 0.0, 0.0, 0.0] for i in range(40)],
    np.float32,
)  # empty anchors, as in real models


class ConstantYolo(torch.nn.Module):
    """Emits ROWS whatever the image (plus 0 x the image, so the graph uses its input)."""

    def __init__(self, layout: str) -> None:
        super().__init__()
        rows = torch.from_numpy(ROWS)
        if layout == "yolov8":  # (4 + C, N), no objectness: fold it into the class scores
            rows = torch.cat([rows[:, :4], rows[:, 4:5] * rows[:, 5:]], dim=1).T
        self.register_buffer("rows", rows.contiguous())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (self.rows + 0.0 * x.mean()).unsqueeze(0)


def _export(tmp_path, layout: str) -> str:
    path = tmp_path / f"tiny_{layout}.onnx"
    torch.onnx.export(
        ConstantYolo(layout),
        (torch.zeros(1, 3, 320, 320),),
        str(path),
        input_names=["images"],
        output_names=["output0"],
        opset_version=17,
        dynamo=False,
    )
    return str(path)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("layout", ["yolov5", "yolov8"])
def test_onnx_backend_decodes_yolo_output(tmp_path, layout):
    det = make_backend("onnx", model=_export(tmp_path, layout), input_size=320)
    rgb = np.zeros((480, 640, 3), np.uint8)
    out = det.detect(rgb, None, DEFAULT_CAMERA)
    assert len(out) == 2
    # letterbox 640x480 -> 320: gain 0.5, 40 px of padding above
    np.testing.assert_allclose(out[0].box, (160.0, 100.0, 240.0, 300.0), atol=1e-3)
    np.testing.assert_allclose(out[1].box, (410.0, 70.0, 470.0, 250.0), atol=1e-3)
    assert out[0].score == pytest.approx(0.9 * 0.95, rel=1e-5)
    assert det.describe()["sha256"]


def test_onnx_backend_errors(tmp_path):
    with pytest.raises(ValueError, match="model"):
        make_backend("onnx")
    with pytest.raises(FileNotFoundError):
        make_backend("onnx", model=str(tmp_path / "missing.onnx"))
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match=r"bad\.onnx"):
        make_backend("onnx", model=str(bad))
    with pytest.raises(ValueError, match="output"):
        decode(np.zeros((2, 3, 4, 5)), "auto", 0)


def test_letterbox_keeps_aspect():
    img, gain, px, py = letterbox(np.full((480, 640, 3), 7, np.uint8), 320)
    assert img.shape == (320, 320, 3) and gain == 0.5 and (px, py) == (0.0, 40.0)
    assert img[0, 0, 0] == 114 and img[100, 100, 0] == 7


def test_hog_backend_runs_and_boxes_lie_in_the_image():
    f = synthetic_scene(2)
    dets = make_backend("hog", scale=1.2).detect(f.rgb, f.depth_mm, f.camera)
    for d in dets:
        x0, y0, x1, y1 = d.box
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480 and 0 < d.score < 1
    with pytest.raises(ValueError, match="rgb"):
        make_backend("hog").detect(None, f.depth_mm, f.camera)
