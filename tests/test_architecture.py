"""The house rules of docs/architecture.md, checked on the source: which layer may import which,
the kernels' independence from the model, and the size limits of modules and functions."""
import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "tongue_ti"
# the layers from the bottom up; a module may import its own layer and those below it
LAYERS = ("base", "kernels", "model", "engine", "paper", "studies", "reports", "cli")
BASE_MODULES = {"errors", "runtime", "templating", "version", "_moved"}
MAX_MODULE_LINES = 700
MAX_FUNCTION_LINES = 200


def layer_of(module: str) -> str:
    """The layer of an absolute module name under tongue_ti ('tongue_ti.model.mesh' → model)."""
    parts = module.split(".")
    if len(parts) == 1:
        return "face"  # tongue_ti/__init__.py: the public API, may import anything
    head = parts[1]
    if head in BASE_MODULES:
        return "base"
    if head not in LAYERS:
        raise AssertionError(f"{module}: not in a layer of docs/architecture.md")
    return head


def package_modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        yield path, ".".join(parts), is_package


def imports(path, module, is_package):
    """(line, absolute target, name) of every import of tongue_ti in the file, also inside
    functions; the target of ``from pkg import name`` is the sub-module when name is one."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = module if is_package else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "tongue_ti":
                continue
            # `from pkg import name`: the name may be a sub-module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                path_of_sub = PKG.parent / sub.replace(".", "/")
                is_module = path_of_sub.with_suffix(".py").exists() or path_of_sub.is_dir()
                yield node.lineno, sub if is_module else target, alias.name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "tongue_ti":
                    yield node.lineno, alias.name, None


MODULES = list(package_modules())


def test_every_module_sits_in_a_layer():
    for _, module, _ in MODULES:
        layer_of(module)


@pytest.mark.parametrize("path,module,is_package", MODULES, ids=[m for _, m, _ in MODULES])
def test_imports_go_down_the_layers(path, module, is_package):
    own = layer_of(module)
    if own == "face":
        return
    bad = []
    for line, target, _ in imports(path, module, is_package):
        t = layer_of(target)  # the face too: `from tongue_ti import x` runs back up
        if t == "face" or LAYERS.index(t) > LAYERS.index(own):
            bad.append(f"line {line}: {target} ({t})")
    assert not bad, f"{module} ({own}) imports a higher layer: {bad}"


def test_the_kernels_import_no_model_and_the_layout_no_taichi():
    for path, module, is_package in MODULES:
        if layer_of(module) != "kernels":
            continue
        for line, target, _ in imports(path, module, is_package):
            assert layer_of(target) in ("kernels", "base") and not target.endswith(".runtime"), \
                f"{module} line {line} imports {target}"
    tree = ast.parse((PKG / "kernels" / "layout.py").read_text())
    names = {a.name for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom))
             for a in n.names} | {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert "taichi" not in names and not any(str(n).startswith("taichi") for n in names)


def test_no_private_name_is_imported_from_another_module():
    bad = []
    for path, module, is_package in MODULES:
        for line, target, name in imports(path, module, is_package):
            own_private_module = target == f"{module}.{name}"  # tongue_ti imports tongue_ti._moved
            if name and name.startswith("_") and not name.startswith("__") and target != module \
                    and not own_private_module:
                bad.append(f"{module} line {line}: {name} from {target}")
    assert not bad, bad


def test_module_and_function_sizes():
    long_modules, long_functions = [], []
    for path, module, _ in MODULES:
        text = path.read_text()
        if len(text.splitlines()) > MAX_MODULE_LINES:
            long_modules.append((module, len(text.splitlines())))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long_functions.append((f"{module}.{node.name}", n))
    assert not long_modules, f"modules over {MAX_MODULE_LINES} lines: {long_modules}"
    assert not long_functions, f"functions over {MAX_FUNCTION_LINES} lines: {long_functions}"


def test_an_old_import_path_warns_and_gives_the_same_module():
    import importlib
    import sys
    import warnings

    import tongue_ti.model.geometry as new

    sys.modules.pop("tongue_ti.geometry", None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = importlib.import_module("tongue_ti.geometry")
    assert old is new
    assert any(issubclass(w.category, DeprecationWarning) and "tongue_ti.model.geometry"
               in str(w.message) for w in caught)
