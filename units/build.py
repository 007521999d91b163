"""Build ``fmus/<unit>.fmu`` from the adapters in ``units/``.

    python -m units.build [--force] [UNIT ...]      (also: ``master build``)

pythonfmu packs the adapter script and a filtered copy of the ``units`` package into the
FMU: only the modules the adapter imports, directly or through other ``units`` modules
(found by reading their ``import`` statements), plus ``units/__init__.py`` and
``units/fmu_base.py``; never the build tooling (this module, ``cfmu``, ``native``, the C
sources). We then rewrite its modelDescription.xml, because pythonfmu 0.7.0 writes no
units and an empty ModelStructure/InitialUnknowns (which ``fmpy validate`` rejects):

* ``UnitDefinitions`` with SI base units and a ``unit`` attribute on every Real;
* ``ModelStructure`` with every output in ``Outputs`` (with its ``dependencies``, from
  the adapter's ``FEEDTHROUGH``) and in ``InitialUnknowns``;
* the sha256 of exactly the files the FMU packs (and of the pythonfmu version and the
  native shim source) in ``resources/units_source.sha256``, so an FMU built from other
  sources is detected by :func:`stale_units` and rebuilt. Editing the build tooling
  changes no FMU's hash: after such an edit, rebuild with ``--force``.

Each FMU's code lives under names of its own: the ``units`` package is packed as
``units_<hash>`` and the adapter script as ``<script>_<hash>`` (hash: the first 12 hex
digits of that sha256), with every ``from units... import`` rewritten to match. Two
different builds of a unit in one host process (one interpreter) then each run their own
code, where a shared ``units`` in ``sys.modules`` would run whichever was imported first;
two copies of the same build share it, as they may.
"""
from __future__ import annotations

import argparse
import ast
import hashlib
import io
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, Iterable, List, Mapping, Sequence, Tuple

import pythonfmu
from pythonfmu.builder import FmuBuilder

from units import native, native_twins
from units.adapters import ADAPTERS, adapter_class, fix_model_description

UNITS_DIR = Path(__file__).resolve().parent
PROJECT_DIR = UNITS_DIR.parent
FMU_DIR = PROJECT_DIR / "fmus"
HASH_MEMBER = "resources/units_source.sha256"
#: files of units/ that build FMUs and are never packed into one
BUILD_TOOLING = ("build.py", "cfmu.py", "native.py", "native_twins.py", "adapters.py")

def _imported_units_modules(source: Path, units_dir: Path) -> List[str]:
    """Names of the ``units`` modules a Python file imports (absolute or relative)."""
    tree = ast.parse(source.read_text(), filename=str(source))
    inside = source.parent == units_dir
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names if a.name.split(".")[0] == "units"]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and (node.module or "").split(".")[0] == "units":
                base = node.module
            elif node.level == 1 and inside:
                base = f"units.{node.module}" if node.module else "units"
            else:
                continue
            names.append(base)
            names += [f"{base}.{a.name}" for a in node.names]  # ``from units import coupling``
    return names


def packed_units_files(script: Path, extra: Iterable[Path] = (), units_dir: Path = UNITS_DIR) -> List[Path]:
    """The ``units`` files an FMU of ``script`` packs: the import closure of the script (and
    of the extra .py files packed beside it) within the package, plus ``__init__.py`` and
    ``fmu_base.py``; sorted, the script itself excluded (pythonfmu packs it at the top)."""
    units_dir = Path(units_dir)
    script = Path(script).resolve()
    packed = {units_dir / "__init__.py", units_dir / "fmu_base.py"}
    todo = [script, *(Path(f).resolve() for f in extra if Path(f).suffix == ".py"), *packed]
    seen = set()
    while todo:
        source = todo.pop()
        if source in seen:
            continue
        seen.add(source)
        for name in _imported_units_modules(source, units_dir):
            parts = name.split(".")[1:]
            module = units_dir.joinpath(*parts).with_suffix(".py") if parts else units_dir / "__init__.py"
            if module.is_file():  # else a name imported from a module, not a module
                packed.add(module)
                todo.append(module)
    for tooling in BUILD_TOOLING:
        if units_dir / tooling in packed:
            raise RuntimeError(f"{script} imports the build tooling units/{tooling}: an FMU must not pack it")
    return sorted(packed - {script})


def packed_hash(script: Path, packed: Iterable[Path], units_dir: Path = UNITS_DIR) -> str:
    """sha256 over the script, the packed ``units`` files (names and bytes), the pythonfmu
    version and the native shim's sources (compiled into the FMU's binary)."""
    digest = hashlib.sha256(pythonfmu.__version__.encode())
    entries = [(Path(script).name, Path(script)), *((f"units/{p.relative_to(units_dir).as_posix()}", p)
                                                    for p in packed), ("shim", native.SHIM_SOURCE),
               ("check", native.CHECK_SOURCE)]
    for name, path in entries:
        digest.update(name.encode() + b"\0")
        digest.update(path.read_bytes())
    return digest.hexdigest()


def adapter_script(unit: str, units_dir: Path = UNITS_DIR) -> Path:
    return Path(units_dir) / f"{ADAPTERS[unit]}.py"


def unit_hash(unit: str, units_dir: Path = UNITS_DIR) -> str:
    """The source hash of the Python unit ``unit``'s FMU (see :func:`packed_hash`)."""
    script = adapter_script(unit, units_dir)
    return packed_hash(script, packed_units_files(script, units_dir=units_dir), units_dir)


def fmu_path(unit: str, dest: Path = FMU_DIR) -> Path:
    return Path(dest) / f"{unit}.fmu"


def built_hash(fmu: Path) -> str | None:
    """The source hash stored in a built FMU, or None if absent or unreadable."""
    try:
        with zipfile.ZipFile(fmu) as archive:
            return archive.read(HASH_MEMBER).decode().strip()
    except (OSError, KeyError, zipfile.BadZipFile):
        return None


def stale_units(dest: Path = FMU_DIR, units: Iterable[str] | None = None,
                units_dir: Path = UNITS_DIR) -> List[str]:
    """Units (default all) whose FMU in dest is missing or was built from other sources;
    units_dir: where the Python units' sources are (the C units' are always units/)."""
    names = list(units) if units is not None else [*ADAPTERS, *native_twins.TWINS]
    current = {u: unit_hash(u, units_dir) if u in ADAPTERS else native_twins.twin_hash(u) for u in names}
    return [u for u in names if built_hash(fmu_path(u, dest)) != current[u]]


def private_names(digest: str, script: Path) -> tuple:
    """(package, module): the names the FMU packs ``units`` and the adapter script under."""
    return f"units_{digest[:12]}", f"{Path(script).stem}_{digest[:12]}"


def rename_units_imports(source: str, package: str, filename: str = "<source>") -> str:
    """``source`` with every absolute import of ``units`` (``from units[.x] import ...``)
    importing ``package`` instead; relative imports stay. ``import units...`` (which binds
    the name ``units`` in the code) is refused."""
    tree = ast.parse(source, filename=filename)
    lines = source.splitlines(keepends=True)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] == "units" for a in node.names):
            raise ValueError(f"{filename}:{node.lineno}: 'import units...' binds the name units, which the FMU "
                             "packs under a name of its own: write 'from units... import ...'")
        if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").split(".")[0] == "units":
            k = node.lineno - 1
            new, count = re.subn(r"\bfrom(\s+)units\b", rf"from\g<1>{package}", lines[k], count=1)
            if count != 1:
                raise ValueError(f"{filename}:{node.lineno}: cannot rewrite {lines[k].strip()!r}")
            lines[k] = new
    return "".join(lines)


def _stage_units(files: Sequence[Path], units_dir: Path, stage: Path, package: str) -> Path:
    """Copy ``files`` (inside units_dir) into ``stage/<package>``, imports renamed, and
    return that folder."""
    folder = stage / package
    for source in files:
        copy = folder / Path(source).relative_to(units_dir)
        copy.parent.mkdir(parents=True, exist_ok=True)
        if copy.suffix == ".py":
            copy.write_text(rename_units_imports(Path(source).read_text(), package, str(source)))
        else:
            shutil.copy2(source, copy)
    return folder


def package_fmu(script: Path, ports, target: Path, project_files: Sequence[Path] = (),
                extra_members: Dict[str, str] | None = None, units_files: Sequence[Path] | None = None,
                units_dir: Path = UNITS_DIR, feedthrough: Mapping[str, Tuple[str, ...]] = {},
                **options) -> Path:
    """pythonfmu-build ``script`` into ``target`` with our modelDescription fix-up.

    ports: the adapter's PORTS (units and causalities for the fix-up); project_files:
    further files packed beside the script (the ``units`` package is always packed, as
    units_files, default :func:`packed_units_files` of the script and project_files);
    extra_members: archive name -> text added to the FMU; feedthrough: the adapter's
    FEEDTHROUGH (the outputs' dependencies, see units.fmu_base); options: pythonfmu model options
    (for example canGetAndSetFMUstate=True). Written atomically (a reader never sees half
    an FMU). sys.path is left as it was (pythonfmu adds the script's folder to it).
    """
    target, units_dir = Path(target), Path(units_dir)
    project_files = [Path(f) for f in project_files]
    if any(f.resolve() == units_dir.resolve() for f in project_files):
        raise ValueError("package_fmu packs the units package itself (only the modules the FMU imports); "
                         "do not pass it in project_files")
    if units_files is None:
        units_files = packed_units_files(script, project_files, units_dir)
    target.parent.mkdir(parents=True, exist_ok=True)
    by_name = {p.name: p for p in ports}
    package, module = private_names(packed_hash(script, units_files, units_dir), script)
    saved_path = list(sys.path)
    with tempfile.TemporaryDirectory(prefix=f"build_{target.stem}_") as tmp:
        stage = Path(tmp) / "stage"
        staged = _stage_units(units_files, units_dir, stage, package)
        staged_script = stage / f"{module}.py"
        staged_script.write_text(rename_units_imports(Path(script).read_text(), package, str(script)))
        try:
            raw = FmuBuilder.build_FMU(staged_script, dest=Path(tmp) / target.name,
                                       project_files=[staged, *project_files], **options)
        finally:
            sys.path[:] = saved_path
            for name in [n for n in sys.modules if n == module or n.split(".")[0] == package]:
                del sys.modules[name]  # the staged copy, imported by pythonfmu's build
        out = io.BytesIO()
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = fix_model_description(data, by_name, feedthrough)
                dst.writestr(item.filename, data)
            for name, text in (extra_members or {}).items():
                dst.writestr(name, text)
        tmp_target = target.with_suffix(".fmu.tmp")
        tmp_target.write_bytes(out.getvalue())
        native.make_host_independent(tmp_target)  # loads in non-Python hosts too
        tmp_target.replace(target)
    return target


def build_unit(unit: str, dest: Path = FMU_DIR, units_dir: Path = UNITS_DIR) -> Path:
    """Build one unit's FMU into dest from the sources in units_dir and return its path
    (the adapter's PORTS, for the model description, come from the imported package)."""
    script = adapter_script(unit, units_dir)
    packed = packed_units_files(script, units_dir=units_dir)
    cls = adapter_class(unit)
    return package_fmu(script, cls.PORTS, fmu_path(unit, dest), feedthrough=cls.FEEDTHROUGH,
                       extra_members={HASH_MEMBER: packed_hash(script, packed, units_dir) + "\n"},
                       units_files=packed, units_dir=units_dir,
                       canGetAndSetFMUstate=True, canSerializeFMUstate=True)


def build(units: Iterable[str] | None = None, dest: Path = FMU_DIR, force: bool = False,
          log=print) -> List[Path]:
    """Build the given units (default all); unless force, only the stale ones."""
    known = [*ADAPTERS, *native_twins.TWINS]  # Python adapters, then units written in C
    names = list(units) if units else known
    unknown = [u for u in names if u not in known]
    if unknown:
        raise SystemExit(f"unknown unit(s) {unknown}; known: {sorted(known)}")
    stale = set(stale_units(dest))
    built = []
    for unit in names:
        if force or unit in stale:
            built.append(build_unit(unit, dest) if unit in ADAPTERS
                         else native_twins.build_twin(unit, fmu_path(unit, dest)))
            log(f"built {built[-1]}")
        else:
            log(f"up to date {fmu_path(unit, dest)}")
    return built


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m units.build", description=__doc__.splitlines()[0])
    parser.add_argument("units", nargs="*", help=f"units to build (default all: {', '.join(ADAPTERS)})")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--dest", type=Path, default=FMU_DIR, help="output folder (default fmus/)")
    args = parser.parse_args(argv)
    build(args.units, args.dest, args.force)
    return 0


if __name__ == "__main__":
    sys.exit(main())
