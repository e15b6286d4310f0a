"""`roughjam example`: the example sweep files as package data; the wheel's contents."""
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from roughjam.cli import main

ROOT = Path(__file__).parents[1]
REPOSITORY_EXAMPLES = sorted(p.stem for p in (ROOT / "examples").glob("*.toml"))


def test_example_lists_every_example_file(capsys):
    assert main(["example"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == REPOSITORY_EXAMPLES
    assert len(REPOSITORY_EXAMPLES) >= 9
    quick = next(line for line in lines if line.startswith("quick "))
    assert "A small grid" in quick


@pytest.mark.parametrize("name", ["quick", "paper.toml"])
def test_example_prints_the_file(name, capsys):
    assert main(["example", name]) == 0
    out = capsys.readouterr().out
    path = ROOT / "examples" / (name if name.endswith(".toml") else f"{name}.toml")
    assert out == path.read_text()


def test_unknown_example_is_one_line_exit_2(capsys):
    assert main(["example", "nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "example must be one of" in err and "quick" in err


@pytest.mark.slow
def test_wheel_holds_the_licence_the_examples_and_the_metadata(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT),
                    "-w", str(tmp_path)], check=True, cwd=tmp_path)
    wheel, = tmp_path.glob("roughjam-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        licence = [n for n in names if n.endswith("LICENSE") and ".dist-info/" in n]
        assert licence and "MIT License" in z.read(licence[0]).decode()
        shipped = sorted(Path(n).stem for n in names
                         if n.startswith("roughjam/examples/") and n.endswith(".toml"))
        assert shipped == REPOSITORY_EXAMPLES
        assert z.read("roughjam/examples/quick.toml") == (ROOT / "examples/quick.toml").read_bytes()
        meta = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "Author: The roughjam developers" in meta or "The roughjam developers" in meta
    assert "Classifier: License :: OSI Approved :: MIT License" in meta
    assert "Keywords:" in meta and "jamming" in meta
