"""Tests of the Python bindings: the answers equal the `jnd` command's bit for bit, the
metrics obey the psychophysics they model, lux obeys the analytic answers, and errors are
exceptions that name what is wrong.

The `jnd` binary is taken from $JND_BIN, or target/release/jnd of the workspace.
"""

import json
import os
import struct
import subprocess
import threading
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

import jnd

ROOT = Path(__file__).resolve().parents[3]
SCENES = ROOT / "scenes"


def jnd_bin() -> str:
    path = Path(os.environ.get("JND_BIN", ROOT / "target" / "release" / "jnd"))
    assert path.is_file(), f"{path}: build the jnd command first (cargo build --release -p jnd-cli) or set JND_BIN"
    return str(path)


def run_jnd(*args) -> str:
    out = subprocess.run([jnd_bin(), *map(str, args)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return out.stdout


def blob(size=128, sigma=6.0, amplitude=0.1, background=50.0):
    """A Gaussian luminance blob of relative `amplitude` on a uniform field (cd/m²)."""
    y, x = np.mgrid[0:size, 0:size] - (size - 1) / 2
    return background * (1.0 + amplitude * np.exp(-(x * x + y * y) / (2 * sigma * sigma)))


def write_png(path: Path, rgb8: np.ndarray) -> None:
    """An 8-bit RGB PNG, written without an imaging library."""
    h, w, _ = rgb8.shape
    raw = b"".join(b"\x00" + rgb8[r].tobytes() for r in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


SUMMARY_KEYS = [
    "width",
    "height",
    "pixels_per_degree",
    "adaptation_luminance",
    "percent_above_threshold",
    "percent_above_2jnd",
    "percent_above_95",
    "max_probability",
    "fixation_probability",
    "detection_probability",
    "pooled_jnd",
]


def assert_same_as_command(py: dict, summary: dict, maps: dict) -> None:
    """The Python answer is the command's: maps bit for bit, every summary number exactly."""
    assert np.array_equal(py["probability"], maps["probability"])
    assert np.array_equal(py["fixation"], maps["fixation"])
    assert np.array_equal(py["reference"], maps["reference"])
    assert np.array_equal(py["test"], maps["test"])
    for key in SUMMARY_KEYS:
        assert py[key] == summary[key], key


def test_vdp_equals_the_command_on_luminance(tmp_path):
    ref, test = blob(amplitude=0.0), blob(amplitude=0.08)
    jnd.write_exr(tmp_path / "r.exr", {"luminance": ref})
    jnd.write_exr(tmp_path / "t.exr", {"luminance": test})
    cli = run_jnd("vdp", tmp_path / "r.exr", tmp_path / "t.exr", "--ppd", 40, "--tonemap", "none",
                  "--map-exr", tmp_path / "m.exr", "--json")
    py = jnd.vdp(ref, test, ppd=40, fixation_map=True)
    assert_same_as_command(py, json.loads(cli), jnd.read_exr(tmp_path / "m.exr"))
    assert py["max_probability"] > 0.5, "an 8 % blob of 0.15° is visible at 40 ppd"


def test_vdp_equals_the_command_through_tone_mapping(tmp_path):
    rgb = np.stack([blob(96, amplitude=0.0, background=800.0)] * 3, axis=-1)
    test = rgb * np.array([1.0, 1.03, 0.9])
    jnd.write_exr(tmp_path / "r.exr", {"beauty": rgb})
    jnd.write_exr(tmp_path / "t.exr", {"beauty": test})
    cli = run_jnd("vdp", tmp_path / "r.exr", tmp_path / "t.exr", "--viewing-distance", 0.7,
                  "--map-exr", tmp_path / "m.exr", "--json")
    py = jnd.vdp(rgb, test, viewing_distance=0.7, tonemap="tumblin-rushmeier", fixation_map=True)
    assert_same_as_command(py, json.loads(cli), jnd.read_exr(tmp_path / "m.exr"))


def test_vdp_equals_the_command_on_srgb_images(tmp_path):
    rng = np.random.default_rng(7)
    ref = rng.integers(40, 200, size=(64, 80, 3), dtype=np.uint8)
    test = ref.copy()
    test[20:40, 30:50] += 12
    write_png(tmp_path / "r.png", ref)
    write_png(tmp_path / "t.png", test)
    cli = run_jnd("vdp", tmp_path / "r.png", tmp_path / "t.png", "--peak-luminance", 250, "--ppd", 30,
                  "--map-exr", tmp_path / "m.exr", "--json")
    py = jnd.vdp(ref, test, encoding="srgb", peak_luminance=250, ppd=30, fixation_map=True)
    assert_same_as_command(py, json.loads(cli), jnd.read_exr(tmp_path / "m.exr"))


def test_aqm_equals_the_command(tmp_path):
    ref, test = blob(96, amplitude=0.0), blob(96, amplitude=0.1)
    velocity = np.zeros((96, 96, 3), dtype=np.float32)
    velocity[..., 0] = 4.0
    jnd.write_exr(tmp_path / "r.exr", {"luminance": ref})
    jnd.write_exr(tmp_path / "t.exr", {"luminance": test, "velocity": velocity})
    cli = run_jnd("aqm", tmp_path / "r.exr", tmp_path / "t.exr", "--ppd", 40, "--tonemap", "none",
                  "--map-exr", tmp_path / "m.exr", "--json")
    py = jnd.aqm(ref, test, velocity[..., :2], ppd=40, fixation_map=True)
    assert_same_as_command(py, json.loads(cli), jnd.read_exr(tmp_path / "m.exr"))
    uniform = jnd.aqm(ref, test, (4.0, 0.0), ppd=40, fixation_map=True)
    assert np.array_equal(uniform["probability"], py["probability"])


def test_identical_images_show_no_difference():
    image = blob(amplitude=0.3)
    out = jnd.vdp(image, image, ppd=40)
    assert out["max_probability"] < 1e-6
    assert out["percent_above_threshold"] == 0.0


def test_detection_rises_with_contrast_and_the_map_marks_the_blob():
    """A psychometric function: the pooled probability rises monotonically with the blob's
    contrast, from invisible (P < 0.25 at 0.2 %) to certain (P > 0.95 at 20 %), and at a
    visible contrast the local map is high over the blob and low far from it."""
    ref = blob(amplitude=0.0)
    p = [jnd.vdp(ref, blob(amplitude=a), ppd=40)["detection_probability"] for a in (0.002, 0.01, 0.03, 0.2)]
    assert all(b >= a for a, b in zip(p, p[1:])), p
    assert p[0] < 0.25 and p[-1] > 0.95, p
    local = jnd.vdp(ref, blob(amplitude=0.2), ppd=40)["probability"]
    assert local[64, 64] > 0.9 and local[5, 5] < 0.05


def test_srgb_floats_and_codes_agree():
    """8-bit codes c and the float codes c/255 are the same display image (within the
    float sRGB curve's rounding: 1e-5 relative in luminance)."""
    rng = np.random.default_rng(3)
    ref = rng.integers(0, 256, size=(48, 48), dtype=np.uint8)
    test = np.clip(ref.astype(int) + 6, 0, 255).astype(np.uint8)
    codes = jnd.vdp(ref, test, encoding="srgb")
    floats = jnd.vdp(ref / 255.0, test / 255.0, encoding="srgb")
    np.testing.assert_allclose(floats["reference"], codes["reference"], rtol=1e-5)
    assert abs(floats["detection_probability"] - codes["detection_probability"]) < 1e-3


def test_motion_follows_the_spatiovelocity_csf():
    """Kelly and Daly's spatiovelocity CSF, for a fixating eye (pursuit_gain 0): a fine
    grating (8 cycles/degree, 0.5 %) moving at 10 °/s (80 Hz on the retina) is less than half
    as visible as still; a coarse one (2 cycles/degree) drifting at 2 °/s (4 Hz) is more than
    1.5× as visible, the band-pass rise of sensitivity at low spatial frequencies."""
    ppd = 40.0
    x = np.arange(128) / ppd
    flat = np.full((128, 128), 50.0)

    def jnds(cycles_per_degree, speed):
        grating = 50.0 * (1 + 0.005 * np.sin(2 * np.pi * cycles_per_degree * x))[None, :].repeat(128, axis=0)
        return jnd.aqm(flat, grating, (speed, 0.0), ppd=ppd, pursuit_gain=0.0)["pooled_jnd"]

    assert jnds(8.0, 10.0) < 0.5 * jnds(8.0, 0.0)
    assert jnds(2.0, 2.0) > 1.5 * jnds(2.0, 0.0)


def test_exr_layers_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    layers = {"beauty": rng.random((20, 30, 3), dtype=np.float32) * 1000, "depth": rng.random((20, 30), dtype=np.float32)}
    jnd.write_exr(tmp_path / "x.exr", layers)
    back = jnd.read_exr(tmp_path / "x.exr")
    assert set(back) == {"beauty", "depth"}
    assert back["beauty"].shape == (20, 30, 3) and back["depth"].shape == (20, 30)
    for name, array in layers.items():
        assert back[name].dtype == np.float32 and np.array_equal(back[name], array)


def test_read_exr_reads_a_render(tmp_path):
    out = tmp_path / "c.exr"
    run_jnd("render", SCENES / "cornell-box.gltf", "-o", out, "--width", 24, "--height", 16, "--photons", 65536,
            "--spp", 1, "--quiet")
    layers = jnd.read_exr(out)
    for name in ("beauty", "direct", "indirect"):
        assert layers[name].shape == (16, 24, 3)
    assert layers["depth"].shape == (16, 24)
    # Luminance is additive: beauty = direct + indirect (f32 rounding).
    np.testing.assert_allclose(layers["beauty"], layers["direct"] + layers["indirect"], rtol=1e-5, atol=1e-4)


def test_lux_inside_the_sphere_is_the_analytic_answer():
    """Inside a closed diffuse sphere (R = 1 m, ρ = 0.5) around an isotropic 100 cd light the
    indirect illuminance is Φρ / (4πR²(1 − ρ)) = 100 lx on any sensor, and the direct is
    I / d² facing the light: 400 lx at 0.5 m, 100 lx at 1 m (the wall, its facets up to
    5·10⁻⁴ R inside). Within the 2 % asked for plus 1 % for the faceting."""
    points = np.array([[0.0, -0.5, 0.0], [0.0, 0.0, 0.5], [0.0, -0.98, 0.0]])
    normals = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    d = jnd.lux(SCENES / "sphere.gltf", points, normals, target_error=0.02, time_limit=120, details=True)
    direct = 100.0 / np.array([0.25, 0.25, 0.98**2])
    np.testing.assert_allclose(d["direct_lux"], direct, rtol=0.01)
    np.testing.assert_allclose(d["indirect_lux"], 100.0, rtol=0.03)
    np.testing.assert_allclose(d["lux"], d["direct_lux"] + d["indirect_lux"], rtol=1e-6)
    assert d["target_reached"] and d["largest_relative_error"] <= 0.02
    assert np.all(d["lux_error"] <= 0.02 * d["lux"] + 1e-9)


def test_lux_equals_the_command(tmp_path):
    rows = [[0.0, -0.5, 0.0, 0.0, 1.0, 0.0], [0.3, 0.2, -0.1, -1.0, 0.0, 0.0]]
    (tmp_path / "p.csv").write_text("x,y,z,nx,ny,nz\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    run_jnd("lux", SCENES / "sphere.gltf", "--points", tmp_path / "p.csv", "-o", tmp_path / "o.csv",
            "--target-error", 0.03, "--seed", 5, "--quiet")
    lines = (tmp_path / "o.csv").read_text().splitlines()
    header = lines[0].split(",")
    cli = np.array([float(line.split(",")[header.index("lux")]) for line in lines[1:]])
    py = jnd.lux(SCENES / "sphere.gltf", np.array(rows), target_error=0.03, seed=5)
    assert py.shape == (2,) and py.dtype == np.float64
    np.testing.assert_allclose(py, cli, rtol=0, atol=5e-7)  # the CSV's six decimals


def test_the_gil_is_released_while_the_metric_computes():
    """While one thread runs the VDP on a 512² pair, another Python thread keeps running."""
    ref, test = blob(512, amplitude=0.0), blob(512, amplitude=0.05)
    jnd.vdp(ref, test)  # the plans for this size, made once
    ticks, done = 0, threading.Event()
    worker = threading.Thread(target=lambda: (jnd.vdp(ref, test), done.set()))
    start = time.perf_counter()
    worker.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    elapsed = time.perf_counter() - start
    assert ticks > 0.3 * elapsed / 0.001, (ticks, elapsed)


@pytest.mark.parametrize(
    "call, error, words",
    [
        (lambda: jnd.vdp(np.ones((8, 8)), np.ones((8, 9))), ValueError, "differ in size"),
        (lambda: jnd.vdp(np.ones((8, 8)), np.full((8, 8), np.nan)), ValueError, "test"),
        (lambda: jnd.vdp(np.ones((8, 8)), -np.ones((8, 8))), ValueError, "negative"),
        (lambda: jnd.vdp(np.ones((8, 8, 2)), np.ones((8, 8, 2))), ValueError, "shape"),
        (lambda: jnd.vdp(np.ones((8, 8)), np.ones((8, 8)), csf="kelly"), ValueError, "csf"),
        (lambda: jnd.vdp(np.ones((8, 8)), np.ones((8, 8)), ppd=30, display_diagonal=0.3), ValueError, "not both"),
        (lambda: jnd.vdp(np.ones((8, 8)), np.ones((8, 8)), ppd=-1), ValueError, "pixels per degree"),
        (lambda: jnd.vdp(np.ones((8, 8)), np.ones((8, 8)), encoding="srgb", tonemap="exposure"), ValueError, "display already"),
        (lambda: jnd.vdp(np.full((8, 8), 2.0), np.ones((8, 8)), encoding="srgb"), ValueError, "within 0…1"),
        (lambda: jnd.vdp(np.array([["a"]]), np.array([["b"]])), TypeError, "dtype"),
        (lambda: jnd.aqm(np.ones((8, 8)), np.ones((8, 8)), np.ones((8, 7, 2))), ValueError, "velocity"),
        (lambda: jnd.read_exr("/nonexistent/x.exr"), FileNotFoundError, "/nonexistent/x.exr"),
        (lambda: jnd.write_exr("/nonexistent/x.exr", {"a": np.ones((2, 2))}), ValueError, "/nonexistent"),
        (lambda: jnd.lux(SCENES / "sphere.gltf", np.zeros((1, 3)), np.zeros(3)), ValueError, "zero length"),
        (lambda: jnd.lux(SCENES / "sphere.gltf", np.zeros((1, 4))), ValueError, "(N, 3)"),
        (lambda: jnd.lux(SCENES / "sphere.gltf", np.zeros((1, 3)), method="radiosity"), ValueError, "radiosity"),
        (lambda: jnd.lux("/nonexistent/s.gltf", np.zeros((1, 3))), FileNotFoundError, "/nonexistent/s.gltf"),
        (lambda: jnd.lux(SCENES / "sphere.gltf", np.zeros((1, 3)), element_size=1e-4, max_memory=200 << 20), ValueError,
         "more than the budget"),
    ],
)
def test_bad_input_is_an_exception_naming_the_problem(call, error, words):
    with pytest.raises(error) as caught:
        call()
    assert words in str(caught.value)


def test_a_short_budget_warns():
    with pytest.warns(UserWarning, match="budget ended"):
        jnd.lux(SCENES / "sphere.gltf", np.zeros((1, 3)), target_error=0.0001, photons=65536)
