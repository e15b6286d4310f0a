"""The package's layering: no import circle, the command line apart, surfaces behind their contract."""
import ast
from pathlib import Path

import pytest

SRC = Path(__file__).parents[1] / "src" / "roughjam"
MODULES = sorted(p for p in SRC.rglob("*.py"))


def imports(path: Path) -> set[str]:
    """Modules of the package that ``path`` imports, as dotted names below roughjam."""
    tree = ast.parse(path.read_text())
    package = path.relative_to(SRC).parent.parts
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = package[:len(package) - node.level + 1]
            mod = (*base, *(node.module.split(".") if node.module else ()))
            if node.module:             # "from .x import y": x (y may be a submodule of it)
                out.add(".".join(mod))
            out.update(".".join((*mod, a.name)) for a in node.names)
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("roughjam"):
            out.add(node.module.removeprefix("roughjam").lstrip("."))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def name(path: Path) -> str:
    parts = path.relative_to(SRC).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@pytest.mark.parametrize("path", [p for p in MODULES if "cli" not in p.relative_to(SRC).parts
                                  and p.name != "__main__.py"], ids=name)
def test_library_modules_know_no_command_line(path):
    found = imports(path)
    assert "argparse" not in found and not any(m == "cli" or m.startswith("cli.") for m in found)


def test_there_is_no_import_circle():
    """Between modules (the package root, which only re-exports, left out)."""
    known = {name(p) for p in MODULES} - {""}
    graph = {name(p): {m for m in imports(p) if m in known and m != name(p)} for p in MODULES}
    state = {}

    def visit(node, trail):
        if state.get(node) == "done":
            return
        assert state.get(node) != "open", f"import circle: {' -> '.join(trail + [node])}"
        state[node] = "open"
        for nxt in sorted(graph[node]):
            visit(nxt, trail + [node])
        state[node] = "done"

    for node in sorted(known):
        visit(node, [])


SURFACE_PARAMETERS = {"n", "mu", "eps"}
OWN_FOLDERS = ("surfaces", "coulomb", "bumpy")    # the models' own modules


@pytest.mark.parametrize("path", [p for p in MODULES if p.parent.name not in OWN_FOLDERS
                                  and p.name != "kernels.py"], ids=name)
def test_only_the_surface_modules_name_the_surface_parameters(path):
    """Outside surfaces/ (and the one dispatch in kernels.py; the Coulomb and bumpy models'
    own modules, coulomb/ and bumpy/, name their mu), code reaches a surface's parameters
    only through the Surface contract, never as surface.n, .mu or .eps."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and node.attr in SURFACE_PARAMETERS:
            raise AssertionError(f"{path.name}:{node.lineno} reads .{node.attr}")


MODEL_NAMES = {"triangle", "sine", "coulomb", "rough", "bumpy"}


@pytest.mark.parametrize("path", [p for p in MODULES if p.parent.name not in OWN_FOLDERS
                                  and p.name != "models.py"], ids=name)
def test_only_the_registry_and_the_models_name_a_model(path):
    """Outside models.py and the models' own modules, code reaches a model through the
    registry and its declarations: no model's name as a string, no probing with hasattr
    or getattr of a model (the legend's word "rough" for the surfaces' curves aside)."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Constant) and node.value in MODEL_NAMES:
            assert (path.name, node.value) == ("plots.py", "rough"), \
                f"{path.name}:{node.lineno} names the model {node.value!r}"
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") in ("hasattr", "getattr"):
            probed = ast.unparse(node.args[0])
            assert not any(w in probed for w in ("surface", "model")), \
                f"{path.name}:{node.lineno} probes {ast.unparse(node)}"
