"""erci's wheel, built from a copy of what it is made of, so that the tree keeps no build/
or erci.egg-info (setuptools writes both beside the sources it builds).

    python scripts/build_wheel.py --out dist          # make wheel
    pip install dist/erci-*.whl -c requirements.lock  # the pinned set, outside make install

The copy holds erci/, hydra_plugins/, conf/, pyproject.toml and README.md; the build uses
this environment's setuptools (no build isolation: nothing is downloaded).
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("erci", "hydra_plugins", "conf", "pyproject.toml", "README.md")


def build_wheel(out: Path) -> Path:
    """Build the wheel into ``out`` from a temporary copy of the tree; return its path."""
    out = out.absolute()
    with tempfile.TemporaryDirectory(prefix="erci-wheel-") as tmp:
        src = Path(tmp) / "src"
        for name in PARTS:
            if (ROOT / name).is_dir():
                shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
            else:
                shutil.copy(ROOT / name, src / name)
        before = set(out.glob("erci-*.whl")) if out.is_dir() else set()
        proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                               "-w", str(out), str(src)], capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise RuntimeError(f"pip wheel failed:\n{proc.stderr[-3000:]}")
    built = sorted(set(out.glob("erci-*.whl")) - before) or sorted(out.glob("erci-*.whl"))
    return built[-1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "dist", help="where the wheel goes (default: dist/)")
    wheel = build_wheel(ap.parse_args(argv).out)
    print(f"wheel: {wheel}\ninstall the pinned set with: pip install {wheel} -c {ROOT / 'requirements.lock'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
