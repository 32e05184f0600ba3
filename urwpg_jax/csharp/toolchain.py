"""Mono, the C# facade assemblies and the compilation of team strategies, cached by content hash.

The facade (``cs/*.cs``: XNA's Vector3/MathHelper, URWPGSim2D.Core's tables, URWPGSim2D.Common's object model,
URWPGSim2D.StrategyLoader's IStrategy, URWPGSim2D.StrategyHelper's Helpers) and the strategy host are compiled
once per content hash into ``<cache>/facade-<hash>/``; a strategy (a ``.cs`` file or a folder of them, a
team's strategy project) once per content hash into ``<cache>/strategy-<hash>/``. ``<cache>`` is
``$URWPG_CSHARP_CACHE`` or ``~/.cache/urwpg-jax/csharp``. A folder is built in a temporary folder beside it
and renamed into place, so concurrent builds never see half a build.

Needs Mono's ``mono`` and ``mcs`` (Debian: ``apt-get install mono-runtime mono-mcs``; ``libmono-system-
drawing4.0-cil`` adds System.Drawing for strategies that use it).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

from ..reference.loader import StrategyLoadError

CACHE_ENV = "URWPG_CSHARP_CACHE"
_CS_DIR = Path(__file__).resolve().parent / "cs"
PROTOCOL_VERSION = 1  # also in cs/Host.cs (Protocol.Version) and protocol.py
HOST_EXE = "urwpg-strategy-host.exe"

# Facade assemblies in build order: (assembly name, source file, references among the earlier ones).
FACADE: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("Microsoft.Xna.Framework", "Xna.cs", ()),
    ("URWPGSim2D.Core", "Core.cs", ()),
    ("URWPGSim2D.Common", "Common.cs", ("Microsoft.Xna.Framework",)),
    ("URWPGSim2D.StrategyLoader", "StrategyLoader.cs", ("URWPGSim2D.Common",)),
    (
        "URWPGSim2D.StrategyHelper",
        "StrategyHelper.cs",
        ("Microsoft.Xna.Framework", "URWPGSim2D.Core", "URWPGSim2D.Common"),
    ),
)
HELPER_ASSEMBLY = "URWPGSim2D.StrategyHelper"
# System assemblies a strategy project may use, referenced when the Mono install has them (the original's
# projects reference these by default).
OPTIONAL_REFERENCES = (
    "System.Drawing",
    "System.Windows.Forms",
    "System.Data",
    "System.Xml.Linq",
    "System.Data.DataSetExtensions",
)
_OWN_HELPER = re.compile(rb"namespace\s+URWPGSim2D\s*\.\s*StrategyHelper\b")
_SKIP_DIRS = {"bin", "obj"}


class MonoNotFoundError(StrategyLoadError):
    """Mono (``mono`` and ``mcs``) is not installed; the message says how to install it. (A StrategyLoadError,
    so the commands print it as a user error.)"""


@dataclasses.dataclass(frozen=True)
class Toolchain:
    """The Mono installation. mono, mcs: executables. version: ``mcs --version``. lib_dir: the folder of
    mscorlib.dll (None if not found). optional: the OPTIONAL_REFERENCES present there."""

    mono: str
    mcs: str
    version: str
    lib_dir: str | None
    optional: tuple[str, ...]

    @property
    def has_drawing(self) -> bool:
        return "System.Drawing" in self.optional


def cache_root() -> Path:
    """``$URWPG_CSHARP_CACHE`` or ``~/.cache/urwpg-jax/csharp``."""
    env = os.environ.get(CACHE_ENV)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "urwpg-jax" / "csharp"


def _lib_dir(mono: str, mcs: str) -> str | None:
    """The folder holding mscorlib.dll: from the mcs launcher script, else the usual install places."""
    candidates: list[Path] = []
    try:
        text = Path(mcs).read_text(errors="replace")[:4000]
        m = re.search(r"(\S+)/mcs\.exe", text)
        if m:
            candidates.append(Path(m.group(1)))
    except (OSError, UnicodeError):
        pass
    root = Path(os.path.realpath(mono)).parent.parent
    candidates += [
        root / "lib" / "mono" / "4.5",
        Path("/usr/lib/mono/4.5"),
        Path("/usr/local/lib/mono/4.5"),
        Path("/Library/Frameworks/Mono.framework/Versions/Current/lib/mono/4.5"),
    ]
    for c in candidates:
        if (c / "mscorlib.dll").is_file():
            return str(c)
    return None


@functools.cache
def toolchain() -> Toolchain:
    """The Mono installation (cached per process).

    Raises:
      MonoNotFoundError: ``mono`` or ``mcs`` is not on PATH, or ``mcs --version`` fails.
    """
    mono, mcs = shutil.which("mono"), shutil.which("mcs")
    if mono is None or mcs is None:
        names = [n for n, p in (("mono", mono), ("mcs", mcs)) if p is None]
        raise MonoNotFoundError(
            f"C# strategies need Mono, but {' and '.join(names)} {'is' if len(names) == 1 else 'are'} not on "
            "PATH; install it (Debian/Ubuntu: "
            "apt-get install mono-runtime mono-mcs libmono-system-drawing4.0-cil; see https://www.mono-project.com)"
        )
    try:
        out = subprocess.run([mcs, "--version"], capture_output=True, text=True, timeout=60, check=True)
    except (OSError, subprocess.SubprocessError) as exc:
        raise MonoNotFoundError(f"C# strategies need Mono, but '{mcs} --version' failed: {exc}") from exc
    lib = _lib_dir(mono, mcs)
    optional = tuple(r for r in OPTIONAL_REFERENCES if lib is not None and (Path(lib) / f"{r}.dll").is_file())
    return Toolchain(mono=mono, mcs=mcs, version=out.stdout.strip(), lib_dir=lib, optional=optional)


def unavailable_reason() -> str | None:
    """None when C# strategies can run here, else why not (for skips and error messages)."""
    try:
        toolchain()
    except MonoNotFoundError as exc:
        return str(exc)
    return None


def _digest(parts: Sequence[bytes]) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return h.hexdigest()[:20]


def _run_mcs(tc: Toolchain, args: list[str], what: str) -> subprocess.CompletedProcess[str]:
    try:
        return subprocess.run([tc.mcs, "-nologo", *args], capture_output=True, text=True, timeout=600)
    except subprocess.TimeoutExpired as exc:
        raise StrategyLoadError(f"compiling {what} with mcs took over 600 s; aborted") from exc


def _errors(out: subprocess.CompletedProcess[str]) -> list[str]:
    lines = (out.stdout + "\n" + out.stderr).splitlines()
    errs = [ln for ln in lines if "error CS" in ln or ln.startswith("error ")]
    return errs or [ln for ln in lines if ln.strip() and "warning CS" not in ln]


def _install(tmp: Path, final: Path) -> Path:
    """Move a finished build into place (another process may have won the race: keep its copy)."""
    try:
        os.replace(tmp, final)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
        if not final.is_dir():
            raise
    return final


def _defines(tc: Toolchain) -> list[str]:
    return ["URWPG_DRAWING"] if tc.has_drawing else []


@functools.cache
def facade_dir() -> Path:
    """The folder with the compiled facade assemblies and the host (built on first use, then cached).

    Raises:
      MonoNotFoundError: no Mono. RuntimeError: the facade does not compile (a bug: report it).
    """
    tc = toolchain()
    defines = _defines(tc)
    sources = [(_CS_DIR / src).read_bytes() for _, src, _ in FACADE] + [(_CS_DIR / "Host.cs").read_bytes()]
    key = _digest([str(PROTOCOL_VERSION).encode(), tc.version.encode(), ",".join(defines).encode(), *sources])
    root = cache_root()
    final = root / f"facade-{key}"
    if (final / HOST_EXE).is_file():
        return final
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="facade-tmp-", dir=root))
    try:
        define_args = [f"-define:{d}" for d in defines]
        for name, src, deps in FACADE:
            refs = [f"-r:{tmp / (d + '.dll')}" for d in deps]
            if name == "URWPGSim2D.Common" and tc.has_drawing:
                refs.append("-r:System.Drawing")
            out = _run_mcs(
                tc,
                [
                    "-langversion:3",
                    "-target:library",
                    "-debug",
                    "-optimize+",
                    *define_args,
                    *refs,
                    f"-out:{tmp / (name + '.dll')}",
                    str(_CS_DIR / src),
                ],
                f"the facade {src}",
            )
            if out.returncode != 0:
                raise RuntimeError(
                    f"the C# facade {src} does not compile with {tc.version} (a bug in urwpg-jax; "
                    "please report it):\n" + "\n".join(_errors(out))
                )
        refs = [
            f"-r:{tmp / (n + '.dll')}"
            for n in ("Microsoft.Xna.Framework", "URWPGSim2D.Common", "URWPGSim2D.StrategyLoader")
        ]
        out = _run_mcs(
            tc,
            [
                "-target:exe",
                "-debug",
                "-optimize+",
                *refs,
                f"-out:{tmp / HOST_EXE}",
                str(_CS_DIR / "Host.cs"),
            ],
            "the strategy host",
        )
        if out.returncode != 0:
            raise RuntimeError(
                "the C# strategy host does not compile (a bug in urwpg-jax; please report it):\n"
                + "\n".join(_errors(out))
            )
        return _install(tmp, final)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def strategy_sources(path: str | os.PathLike[str]) -> tuple[Path, list[Path]]:
    """(root, sources) of a strategy given as a ``.cs`` file or a folder of ``.cs`` files.

    A folder holding one Visual Studio project file (``*.csproj``) gives the sources the project compiles
    (its ``<Compile Include="...">`` items), so stale copies lying beside them are left out, as in the team's
    own build. Otherwise the folder is searched recursively, skipping ``bin``/``obj`` and hidden folders
    (build output); sources are sorted by relative path.

    Raises:
      FileNotFoundError: no such file or folder, or a file the project lists is missing. StrategyLoadError:
        not a .cs file, a folder without any, or an unreadable project file.
    """
    p = Path(path)
    if p.is_file():
        if p.suffix.lower() != ".cs":
            raise StrategyLoadError(
                f"C# strategy {str(p)!r} is not a .cs file; give a .cs file or a folder of them"
            )
        return p.parent, [p.resolve()]
    if not p.is_dir():
        raise FileNotFoundError(
            f"C# strategy {str(p)!r} does not exist; give a .cs file or a folder of .cs files "
            "(a team's strategy project)"
        )
    projects = sorted(p.glob("*.csproj"))
    if len(projects) == 1:
        return p, _project_sources(projects[0])
    found = []
    for dirpath, dirnames, filenames in os.walk(p):
        dirnames[:] = sorted(d for d in dirnames if d.lower() not in _SKIP_DIRS and not d.startswith("."))
        found += [Path(dirpath) / f for f in filenames if f.lower().endswith(".cs")]
    if not found:
        raise StrategyLoadError(
            f"C# strategy folder {str(p)!r} holds no .cs files (bin/ and obj/ are skipped)"
        )
    return p, sorted((f.resolve() for f in found), key=lambda f: os.path.relpath(f, p.resolve()))


def _project_sources(project: Path) -> list[Path]:
    """The ``.cs`` files a ``.csproj`` compiles (``<Compile Include>``, paths relative to the project)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(project).getroot()
    except (ET.ParseError, OSError) as exc:
        raise StrategyLoadError(f"C# project {str(project)!r} cannot be read: {exc}") from exc
    files = []
    for el in root.iter():
        if el.tag.rsplit("}", 1)[-1] == "Compile" and el.get("Include", "").lower().endswith(".cs"):
            f = (project.parent / el.get("Include", "").replace("\\", "/")).resolve()
            if not f.is_file():
                raise FileNotFoundError(
                    f"C# project {str(project)!r} compiles {el.get('Include')!r}, which is missing")
            files.append(f)
    if not files:
        raise StrategyLoadError(f"C# project {str(project)!r} compiles no .cs files (no <Compile Include>)")
    return files


def _utf8_sources(blobs: list[tuple[Path, bytes]], into: Path) -> tuple[list[Path], dict[str, str]]:
    """The sources mcs reads as UTF-8: a file that is not UTF-8 (an older editor's GB2312/GBK, the usual
    encoding of Chinese Windows) is decoded as GB18030 and written as UTF-8 into ``into``. Returns the paths
    to compile and {copy: original} to name the originals in compiler messages."""
    out, renamed = [], {}
    for k, (src, b) in enumerate(blobs):
        try:
            b.decode("utf-8")
            out.append(src)
            continue
        except UnicodeDecodeError:
            pass
        try:
            text = b.decode("gb18030")
        except UnicodeDecodeError as exc:
            raise StrategyLoadError(f"C# source {str(src)!r} is neither UTF-8 nor GB18030/GBK text: {exc}") \
                from exc
        copy = into / "src" / f"{k}_{src.name}"
        copy.parent.mkdir(parents=True, exist_ok=True)
        copy.write_text(text, encoding="utf-8-sig")
        out.append(copy)
        renamed[str(copy)] = str(src)
    return out, renamed


@dataclasses.dataclass(frozen=True)
class CompiledStrategy:
    """A compiled strategy. dll: the assembly. sources: the .cs files. own_helper: the project brings its
    own URWPGSim2D.StrategyHelper (the facade's is left out). label: how messages name it."""

    dll: Path
    sources: tuple[Path, ...]
    own_helper: bool
    label: str


def compile_strategy(path: str | os.PathLike[str]) -> CompiledStrategy:
    """Compile a strategy (a ``.cs`` file or a folder of them) against the facade; cached by content hash.

    The sources are compiled together with ``mcs -target:library`` (the default C# language version, which
    accepts the original's C# 3) against the facade and the usual System assemblies. A project that declares
    ``namespace URWPGSim2D.StrategyHelper`` (its own, often modified, StrategyHelper.cs) is compiled without
    the facade's Helpers assembly, as real teams compile theirs into the strategy.

    Raises:
      MonoNotFoundError: no Mono. FileNotFoundError: no such path. StrategyLoadError: not C# sources, or they
        do not compile (the message holds mcs's errors with file and line).
    """
    tc = toolchain()
    facade = facade_dir()
    root, sources = strategy_sources(path)
    label = str(path)
    blobs = [(s, s.read_bytes()) for s in sources]
    own_helper = any(_OWN_HELPER.search(b) for _, b in blobs)
    key = _digest(
        [
            facade.name.encode(),
            b"own" if own_helper else b"shared",
            ",".join(tc.optional).encode(),
            *(os.path.relpath(s, root.resolve()).encode() + b"\0" + b for s, b in blobs),
        ]
    )
    stem = Path(path).stem if Path(path).is_file() else Path(path).resolve().name
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", stem) or "Strategy"
    if name.lower().startswith(("urwpgsim2d.", "microsoft.xna")) or name == HOST_EXE[:-4]:
        name = "Strategy"
    final = cache_root() / f"strategy-{key}"
    dll = final / f"{name}.dll"
    if dll.is_file():
        return CompiledStrategy(dll, tuple(sources), own_helper, label)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="strategy-tmp-", dir=final.parent))
    try:
        facade_refs = [n for n, _, _ in FACADE if not (own_helper and n == HELPER_ASSEMBLY)]
        refs = [f"-r:{facade / (n + '.dll')}" for n in facade_refs]
        refs += ["-r:System.Core", "-r:System.Xml"] + [f"-r:{r}" for r in tc.optional]
        compiled, renamed = _utf8_sources(blobs, tmp)
        out = _run_mcs(
            tc,
            ["-target:library", "-debug", *refs, f"-out:{tmp / dll.name}", *(str(s) for s in compiled)],
            f"C# strategy {label}",
        )
        if out.returncode != 0:
            errs = _errors(out)
            for copy, original in renamed.items():  # name the team's own files, not the UTF-8 copies
                errs = [e.replace(copy, original) for e in errs]
            raise StrategyLoadError(
                f"C# strategy {label} does not compile ({tc.version}):\n" + "\n".join(errs)
            )
        _install(tmp, final)
        return CompiledStrategy(dll, tuple(sources), own_helper, label)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
