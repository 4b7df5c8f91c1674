"""solvers/ imports only numpy, scipy, pydantic and the standard library (DESIGN.md §2)."""
import ast
import sys
from pathlib import Path

ALLOWED = {"numpy", "scipy", "pydantic", "pydantic_core", "solvers", "typing_extensions"}
# a compiled kernel library, behind one small module (DESIGN.md §2)
KERNEL_MODULES = {"numba": {"solvers/track/_kernels.py", "solvers/vehicle_dynamics/_kernel.py",
                            "solvers/diagnosis/_kernels.py"}}
ROOT = Path(__file__).resolve().parents[2] / "solvers"


def _imports(path: Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")[0], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0], node.lineno


def test_solvers_import_only_numerics():
    stdlib = set(sys.stdlib_module_names)
    bad = []
    files = list(ROOT.rglob("*.py"))
    assert len(files) > 5
    for f in files:
        for mod, line in _imports(f):
            if mod in KERNEL_MODULES and str(f.relative_to(ROOT.parent)) in KERNEL_MODULES[mod]:
                continue
            if mod not in ALLOWED and mod not in stdlib:
                bad.append(f"{f.relative_to(ROOT.parent)}:{line} imports {mod}")
    assert not bad, "solvers/ must import only numpy/scipy/pydantic:\n" + "\n".join(bad)


def test_boundary_check_catches_a_forbidden_import(tmp_path):
    p = tmp_path / "x.py"
    p.write_text("import fastapi\nfrom numpy import fft\n")
    assert [m for m, _ in _imports(p)] == ["fastapi", "numpy"]
