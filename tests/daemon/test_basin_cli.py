"""``qbotd basin`` from the command line: the JSON figures, the PNG, the region file, --help."""

from __future__ import annotations

import json
import math
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from qbotd.basin.picture import CATEGORIES, CELL_PX, picture_size
from qbotd.cli.basin import angle, span
from qbotd.cli.main import main
from qbotd.control.start_region import load_region


def _png_chunks(data: bytes) -> list[tuple[bytes, bytes]]:
    """Every chunk of a PNG, each CRC checked (a reader independent of Pillow)."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, i = [], 8
    while i < len(data):
        (length,) = struct.unpack(">I", data[i : i + 4])
        kind, body = data[i + 4 : i + 8], data[i + 8 : i + 8 + length]
        (crc,) = struct.unpack(">I", data[i + 8 + length : i + 12 + length])
        assert zlib.crc32(kind + body) == crc, kind
        chunks.append((kind, body))
        i += 12 + length
    assert chunks[0][0] == b"IHDR" and chunks[-1][0] == b"IEND"
    return chunks


def test_basin_cli_writes_a_valid_png_and_a_region(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prefix = tmp_path / "small"
    argv = [
        "basin", "--table", "builtin:circle_r0.2_T3.6", "--x-range=-0.1,0.2", "--y-range=-0.1,0.1",
        "--theta-range=-pi,pi", "--theta-step", "pi/2", "--step", "0.1", "--jobs", "1",
        "--out", str(prefix), "--json",
    ]  # fmt: skip
    assert main(argv) == 0
    out, err = capsys.readouterr()
    report = json.loads(out)
    assert report["starts"] == 4 * 3 * 4 and report["grid"] == [4, 3, 4]
    assert "basin: 48/48 starts (100 %)" in err  # progress on stderr
    data = (tmp_path / "small.png").read_bytes()
    chunks = _png_chunks(data)
    width, height, depth, colour = struct.unpack(">IIBB", chunks[0][1][:10])
    assert (width, height) == picture_size((4, 3, 4)) == tuple(report["png_size"])
    assert (depth, colour) == (8, 2)  # 8-bit RGB
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    assert len(raw) == height * (1 + 3 * width)
    region = load_region(tmp_path / "small.npz")
    assert region.table == "builtin:circle_r0.2_T3.6" and region.results["converged"].shape == (4, 3, 4)
    assert int(region.results["converged"].sum()) == report["converged"]
    # the first heading panel's cell (0, 0) has the colour of its outcome
    image = Image.open(tmp_path / "small.png").convert("RGB")
    from qbotd.basin.picture import _panel_origin, categories
    from qbotd.basin.report import criterion_of
    from qbotd.config import Config

    x0, y0 = _panel_origin(1, (4, 3, 4))
    cat = int(categories(region.results, criterion_of(Config()))[0, 0, 0])
    px = image.getpixel((x0 + CELL_PX // 2, y0 + 2 * CELL_PX + CELL_PX // 2))
    assert px == CATEGORIES[cat][1]


def test_basin_help_ends_with_an_example() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "qbotd", "basin", "--help"], capture_output=True, text=True, timeout=60, check=True
    ).stdout
    tail = out.rstrip().splitlines()[-4:]
    assert tail[0].startswith("example") and "qbotd basin --table builtin:circle_r0.5_T9" in tail[1]
    assert "--kobuki-latency" in out and "--pose-noise" not in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--x-range", "1,0"], "expected A <= B"),
        (["--theta-step=-pi"], "must be > 0"),
        (["--x-range", "-1,1"], "--x-range: expected one argument"),
        (["--pose-noise", "0.01"], "unrecognized arguments"),
    ],
)
def test_bad_arguments_exit_2(tmp_path: Path, argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["basin", "--table", "builtin:circle_r0.2_T3.6", "--out", str(tmp_path / "x"), *argv])
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_a_config_with_pose_noise_is_refused_by_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "c.toml"
    config.write_text("[plant]\npose_noise_m = 0.003\n")
    status = main(["basin", "--table", "builtin:circle_r0.2_T3.6", "--config", str(config), "--out", str(tmp_path / "x")])
    assert status == 2 and "plant.pose_noise_m: the basin sweep is deterministic" in capsys.readouterr().err


def test_angles_and_spans() -> None:
    assert angle("pi/8") == pytest.approx(math.pi / 8) and angle("-pi") == -math.pi
    assert angle("2pi") == pytest.approx(2 * math.pi) and angle("0.25") == 0.25
    assert span("-pi,pi") == (-math.pi, math.pi)
    assert np.allclose(span("-1,1"), (-1.0, 1.0))


def test_an_out_prefix_in_a_missing_directory_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["basin", "--table", "builtin:circle_r0.2_T3.6", "--out", str(tmp_path / "no" / "x")])
    assert status == 2 and "--out: no directory" in capsys.readouterr().err
