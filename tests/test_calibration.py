import numpy as np
import pytest

from mvbench.calibration import read_extrinsics, read_intrinsics, read_opencv_xml, write_camera, write_opencv_xml
from mvbench.errors import CalibrationError
from mvbench.geometry import Camera, rodrigues

from conftest import need_data


@pytest.mark.parametrize("style", ["matrix", "binary", "bare"])
def test_write_then_read_is_exact(tmp_path, style):
    rng = np.random.default_rng(0)
    nodes = {"rvec": rng.normal(size=(3, 1)), "tvec": rng.normal(size=(3, 1)) * 1e3}
    write_opencv_xml(tmp_path / "e.xml", nodes, style=style)
    back = read_opencv_xml(tmp_path / "e.xml")
    for k, v in nodes.items():
        assert np.array_equal(back[k].ravel(), v.ravel())


def test_write_camera_round_trip_in_centimetres(tmp_path):
    rng = np.random.default_rng(1)
    cam = Camera(K=np.array([[1700.0, 0, 950], [0, 1710, 530], [0, 0, 1]]), R=rodrigues(rng.normal(size=3)),
                 t=rng.normal(size=3) * 5, dist=rng.normal(size=5) * 0.01, name="CVLab1")
    write_camera(tmp_path, cam, intrinsic_dirs=("intrinsic_zero", "intrinsic_original"), unit=0.01, extrinsic_style="bare")
    K, dist = read_intrinsics(tmp_path / "intrinsic_original" / "intr_CVLab1.xml")
    _, dist0 = read_intrinsics(tmp_path / "intrinsic_zero" / "intr_CVLab1.xml")
    rvec, tvec = read_extrinsics(tmp_path / "extrinsic" / "extr_CVLab1.xml", unit=0.01)
    assert np.array_equal(K, cam.K) and np.array_equal(dist, cam.dist) and not dist0.any()
    assert np.allclose(rodrigues(rvec), cam.R, atol=1e-12) and np.allclose(tvec, cam.t, atol=1e-12)


def test_base64_binary_calibration_of_the_multiviewx_plus_sample():
    p = need_data("multiviewx_plus_demo", "calibrations", "extrinsic", "extr_Camera1.xml")
    rvec, tvec = read_extrinsics(p)
    assert rvec.shape == (3,) and np.isfinite(rvec).all()
    # the plain-text sibling camera in MultiviewX has the same rotation family (about -1.9, -2.5)
    assert abs(rvec[1] + 1.91) < 0.05 and abs(rvec[2] + 2.49) < 0.05 and abs(tvec[2]) > 1


def test_wildtrack_bare_rvec_tvec_nodes_in_centimetres():
    p = need_data("wildtrack", "calibrations", "extrinsic", "extr_CVLab1.xml")
    _, t_cm = read_extrinsics(p, unit=1.0)
    _, t_m = read_extrinsics(p, unit=0.01)
    assert np.allclose(t_m * 100, t_cm) and np.linalg.norm(t_m) < 50


def test_missing_node_names_the_file_and_the_node(tmp_path):
    write_opencv_xml(tmp_path / "intr_X.xml", {"foo": np.eye(3)})
    with pytest.raises(CalibrationError, match=r"intr_X\.xml.*camera_matrix"):
        read_intrinsics(tmp_path / "intr_X.xml")


def test_broken_xml_names_the_file_and_line(tmp_path):
    (tmp_path / "e.xml").write_text("<?xml version='1.0'?>\n<opencv_storage>\n<rvec>1 2 3\n</opencv_storage>\n")
    with pytest.raises(CalibrationError, match=r"e\.xml:\d+: not a valid XML"):
        read_opencv_xml(tmp_path / "e.xml")
