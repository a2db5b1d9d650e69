"""``study/`` is pure science: no web, database or validation frameworks, and no ``server``."""

import ast
import pathlib
import subprocess
import sys

FORBIDDEN = ("server", "fastapi", "sqlalchemy", "pydantic", "alembic", "uvicorn", "starlette", "httpx")
STUDY = pathlib.Path(__file__).resolve().parents[1] / "study"


def _imported_roots(path: pathlib.Path) -> set[str]:
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            roots.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def test_no_study_module_imports_a_forbidden_package():
    files = sorted(STUDY.rglob("*.py"))
    assert files
    for path in files:
        assert not (_imported_roots(path) & set(FORBIDDEN)), path


def test_importing_every_study_module_loads_none_of_them():
    modules = [
        "study." + ".".join(p.relative_to(STUDY).with_suffix("").parts)
        for p in STUDY.rglob("*.py")
        if p.name != "__init__.py"
    ]
    code = (
        "import importlib, sys\n"
        f"for m in {modules!r}: importlib.import_module(m)\n"
        f"print(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
