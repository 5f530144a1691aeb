"""Headless Chromium (Debian's `chromium`) for the playback tests: screenshots of local pages."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--hide-scrollbars",
]
WIDTH, HEIGHT = 800, 600


def chromium() -> str:
    """The browser's path; fails under CI (which installs it), skips elsewhere."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed; .ci/run installs it with apt-get")
        pytest.skip("chromium is not installed (apt-get install chromium)")
    return path


def screenshot(page: Path, virtual_time_ms: int, fragment: str = "") -> np.ndarray:
    """Load ``page`` in headless Chromium, let ``virtual_time_ms`` of virtual time pass, and
    return the screenshot as an (H, W, 3) uint8 array."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "shot.png"
        url = page.resolve().as_uri() + (f"#{fragment}" if fragment else "")
        cmd = [
            chromium(), *FLAGS, f"--user-data-dir={tmp}/profile",
            f"--window-size={WIDTH},{HEIGHT}", f"--virtual-time-budget={virtual_time_ms}",
            f"--screenshot={out}", url,
        ]  # fmt: skip
        subprocess.run(cmd, capture_output=True, timeout=120, check=False)
        assert out.is_file(), "chromium wrote no screenshot"
        return np.asarray(Image.open(out).convert("RGB"))


def project(points: np.ndarray, eye: np.ndarray, fov_deg: float = 75.0) -> np.ndarray:
    """Pixel coordinates (N, 2) of world points seen by a pinhole camera at ``eye`` looking at
    the origin with z up (meshcat's default camera), in a WIDTH x HEIGHT image."""
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    d = np.atleast_2d(points) - eye
    depth = d @ forward
    t = np.tan(np.radians(fov_deg) / 2)
    x_ndc = (d @ right) / (depth * t * WIDTH / HEIGHT)
    y_ndc = (d @ up) / (depth * t)
    return np.stack([(x_ndc + 1) / 2 * WIDTH, (1 - y_ndc) / 2 * HEIGHT], axis=1)


def color_near(img: np.ndarray, px: np.ndarray, rgb: tuple[int, int, int], radius: int = 30,
               tol: int = 60) -> int:  # fmt: skip
    """How many pixels within ``radius`` of pixel ``px`` (x, y) are within ``tol`` of ``rgb``
    in every channel, after normalising each pixel's brightness (shading)."""
    x, y = (int(v) for v in np.round(px[:2]))
    patch = img[max(0, y - radius) : y + radius, max(0, x - radius) : x + radius].astype(float)
    target = np.array(rgb, dtype=float)
    scale = patch.max(axis=2, keepdims=True) / max(target.max(), 1.0)
    norm = patch / np.maximum(scale, 1e-6)
    close = np.all(np.abs(norm - target) < tol, axis=2) & (patch.max(axis=2) > 40)
    return int(close.sum())


def dump_dom(page: Path, virtual_time_ms: int) -> str:
    """Load ``page`` in headless Chromium, let ``virtual_time_ms`` of virtual time pass, and
    return the page's DOM as serialised then (after its scripts ran)."""
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [
            chromium(), *FLAGS, f"--user-data-dir={tmp}/profile",
            f"--window-size={WIDTH},{HEIGHT}", f"--virtual-time-budget={virtual_time_ms}",
            "--dump-dom", page.resolve().as_uri(),
        ]  # fmt: skip
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        assert "<html" in res.stdout, f"chromium dumped no DOM: {res.stderr[-500:]}"
        return res.stdout
