"""A driver from outside the repository: installed with a ``qbotd.drivers`` entry point into
a temporary directory (never the venv, offline), found by the registry of a real ``qbotd
run``, and held to every safety check: its bump event, its silence and its stale pose each
fault the run and leave it commanded to zero."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent

PYPROJECT = """\
[build-system]
requires = []
build-backend = "wheelmaker"
backend-path = ["."]

[project]
name = "qbotd-unicycle-driver"
version = "0.1"

[project.entry-points."qbotd.drivers"]
unicycle = "unicycle_driver:driver"
"""

# A PEP 517 backend of a few lines, in the package's tree, so the install needs no build
# tools and no network: a wheel of the package with the pyproject's entry points.
BACKEND = """\
import base64, hashlib, pathlib, tomllib, zipfile

def build_wheel(wheel_directory, config_settings=None, metadata_directory=None):
    project = tomllib.loads(pathlib.Path("pyproject.toml").read_text())["project"]
    name, version = project["name"].replace("-", "_"), project["version"]
    info = f"{name}-{version}.dist-info"
    points = "".join(
        f"[{group}]\\n" + "".join(f"{k} = {v}\\n" for k, v in entries.items())
        for group, entries in project["entry-points"].items()
    )
    files = {f"{info}/METADATA": f"Metadata-Version: 2.1\\nName: {project['name']}\\nVersion: {version}\\n",
             f"{info}/WHEEL": "Wheel-Version: 1.0\\nGenerator: wheelmaker\\nRoot-Is-Purelib: true\\nTag: py3-none-any\\n",
             f"{info}/entry_points.txt": points}
    for path in sorted(pathlib.Path("unicycle_driver").rglob("*.py")):
        files[path.as_posix()] = path.read_text()
    wheel = f"{name}-{version}-py3-none-any.whl"
    record = []
    with zipfile.ZipFile(pathlib.Path(wheel_directory) / wheel, "w") as z:
        for path, text in files.items():
            data = text.encode()
            z.writestr(path, data)
            digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            record.append(f"{path},sha256={digest},{len(data)}")
        z.writestr(f"{info}/RECORD", "\\n".join([*record, f"{info}/RECORD,,"]) + "\\n")
    return wheel
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The package, pip-installed into a directory of its own."""
    root = tmp_path_factory.mktemp("outside")
    package = root / "src" / "unicycle_driver"
    package.mkdir(parents=True)
    shutil.copy(HERE / "unicycle_driver.py", package / "__init__.py")
    (root / "src" / "pyproject.toml").write_text(PYPROJECT)
    (root / "src" / "wheelmaker.py").write_text(BACKEND)
    target = root / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
         "--no-index", "--target", str(target), str(root / "src")],
        check=True, capture_output=True, timeout=120, cwd=root,
    )  # fmt: skip
    return target


def env_with(site: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def config(tmp_path: Path, base: str, pose: str, name: str = "robot.toml") -> Path:
    path = tmp_path / name
    path.write_text(
        f'[drivers]\nbase = "{base}"\npose = "{pose}"\n'
        f'[unicycle]\nlog = "{tmp_path / "commands.json"}"\n'
        "[run]\nautostart = true\n[telemetry]\nenabled = false\n[recording]\nenabled = false\n"
    )
    return path


def start(tmp_path: Path, site: Path, base: str, pose: str = "unicycle:") -> subprocess.Popen[bytes]:
    cfg = config(tmp_path, base, pose)
    with open(tmp_path / "stderr.log", "wb") as err:
        return subprocess.Popen([sys.executable, "-m", "qbotd", "run", "--config", str(cfg)],
                                stderr=err, stdout=subprocess.DEVNULL, env=env_with(site))  # fmt: skip


def fault_of(proc: subprocess.Popen[bytes], log: Path, deadline_s: float = 30.0) -> str:
    """The daemon's fault line; then the daemon is stopped with SIGTERM, as systemd does."""
    end = time.monotonic() + deadline_s
    fault = ""
    while not fault and time.monotonic() < end and proc.poll() is None:
        time.sleep(0.05)
        fault = next((s for s in log.read_text().splitlines() if "mode fault:" in s), "")
    time.sleep(0.3)  # ticks after the fault: they must command zero
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=15)
    assert proc.returncode == 0, log.read_text()
    return fault


def check_zero_after(log_path: Path, mark: str, margin_s: float) -> None:
    log = json.loads(log_path.read_text())
    when = log["marks"][mark] + margin_s
    assert any(v for t, v, _ in log["commands"] if t < when), "it never drove"
    after = [(v, w) for t, v, w in log["commands"] if t >= when]
    assert after and all(u == (0.0, 0.0) for u in after), after[:5]
    assert log["commands"][-1][1:] == [0.0, 0.0]


def test_the_registry_finds_it_and_lists_it_when_asked_wrong(site: Path, tmp_path: Path) -> None:
    cfg = config(tmp_path, "unicycle:", "unicycle:")
    code = (
        "from drivers.registry import default_registry as r; print(','.join(r().schemes()));"
        f"from qbotd.config import load_config; print(load_config({str(cfg)!r}).drive_sink)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env_with(site), timeout=60, check=True).stdout.split()  # fmt: skip
    assert out == ["kobuki,natnet,odometry,plant,unicycle", "unicycle"]
    bad = config(tmp_path, "unicykle:", "unicycle:", "typo.toml")
    proc = subprocess.run([sys.executable, "-m", "qbotd", "run", "--config", str(bad)],
                          capture_output=True, text=True, env=env_with(site), timeout=60)  # fmt: skip
    assert proc.returncode == 2
    assert "unknown driver scheme 'unicykle' (known: kobuki, natnet, odometry, plant, unicycle)" in proc.stderr
    # qbotd stop-base goes through the same registry: it opens the base, stops and closes it
    proc = subprocess.run([sys.executable, "-m", "qbotd", "stop-base", "--config", str(cfg)],
                          capture_output=True, text=True, env=env_with(site), timeout=60)  # fmt: skip
    assert proc.returncode == 0 and "stop sent to unicycle:" in proc.stderr, proc.stderr
    assert json.loads((tmp_path / "commands.json").read_text())["commands"][-1][1:] == [0.0, 0.0]


def test_every_safety_check_applies_to_it(site: Path, tmp_path: Path) -> None:
    cases = {
        "bump": ("unicycle:?bump_after=0.3", "unicycle:", "bumper pressed (front)", 0.0),
        "silent": ("unicycle:?silent_after=0.3", "unicycle:", "base feedback silent", 0.15),
        "stale": ("unicycle:", "unicycle:?stale_after=0.3", "mocap lost", 0.6),
    }
    procs = {}
    for name, (base, pose, _, _) in cases.items():  # in parallel: one start-up's wait for all
        (tmp_path / name).mkdir()
        procs[name] = start(tmp_path / name, site, base, pose)
    faults = {name: fault_of(proc, tmp_path / name / "stderr.log") for name, proc in procs.items()}
    for name, (_, _, reason, margin_s) in cases.items():
        assert reason in faults[name], (name, faults[name])
        check_zero_after(tmp_path / name / "commands.json", name, margin_s)
