"""Fonts for team names in any script (CJK included), for the GIF renderer and the HTML viewer.

Team names come from ``GetTeamName`` and are often Chinese; matplotlib's default fonts have no CJK glyphs
and print one "Glyph ... missing" warning per character and frame. :func:`find_font` looks for an installed
font that covers a text (CJK fonts first: Noto Sans CJK / Source Han Sans, both SIL OFL 1.1; Droid Sans
Fallback, Apache 2.0; WenQuanYi, GPL with the font-embedding exception; then fontconfig's answer) and that
allows embedding and subsetting (its OS/2 ``fsType`` has neither the "restricted licence" bit 0x0002 nor the
"no subsetting" bit 0x0100). :func:`subset_font` cuts it down to the glyphs of that text with fontTools (a
matplotlib dependency), keeping the copyright and licence name records, so the viewer can inline a few
kilobytes instead of relying on the reader's fonts. On Debian, ``apt-get install fonts-noto-cjk`` provides
one.
"""

from __future__ import annotations

import dataclasses
import functools
import glob
import os
import shutil
import subprocess
import warnings
from collections.abc import Iterable
from typing import Any

# Preferred font files by base name, in order (first found wins).
CJK_CANDIDATES: tuple[str, ...] = (
    "NotoSansCJK-Regular.ttc",
    "NotoSansCJKsc-Regular.otf",
    "NotoSansSC-Regular.otf",
    "NotoSansSC-Regular.ttf",
    "SourceHanSans-Regular.ttc",
    "SourceHanSansSC-Regular.otf",
    "DroidSansFallbackFull.ttf",
    "DroidSansFallback.ttf",
    "wqy-microhei.ttc",
    "wqy-zenhei.ttc",
)
FONT_DIRS: tuple[str, ...] = (
    "/usr/share/fonts",
    "/usr/local/share/fonts",
    "~/.local/share/fonts",
    "~/.fonts",
    "/Library/Fonts",
    "/System/Library/Fonts",
    "C:/Windows/Fonts",
)
FS_TYPE_RESTRICTED = 0x0002  # OS/2 fsType: restricted licence embedding (no embedding allowed)
FS_TYPE_NO_SUBSETTING = 0x0100
# name records kept in a subset: family/style/version (1-6), copyright (0), licence text and URL (13, 14)
KEEP_NAME_IDS = (0, 1, 2, 3, 4, 5, 6, 13, 14)


@dataclasses.dataclass(frozen=True)
class FontFile:
    """One face of an installed font file.

    Attributes: path: the file. index: face number in a collection (.ttc), else 0. family: its family name.
    """

    path: str
    index: int
    family: str


def needs_font(text: str) -> str:
    """The characters of ``text`` that need more than ASCII (sorted, unique; "" for plain ASCII)."""
    return "".join(sorted({ch for ch in text if ord(ch) > 0x7E}))


def _open(path: str, index: int) -> Any:
    from fontTools.ttLib import TTFont

    return TTFont(path, fontNumber=index, lazy=True)


def _faces(path: str) -> int:
    if not path.lower().endswith((".ttc", ".otc")):
        return 1
    try:
        from fontTools.ttLib import TTCollection

        with TTCollection(path, lazy=True) as ttc:
            return len(ttc.fonts)
    except Exception:  # noqa: BLE001  (an unreadable file is simply not a candidate)
        return 0


@functools.lru_cache(maxsize=64)
def _face_info(path: str, index: int) -> tuple[frozenset[int], int, str] | None:
    """(code points covered, fsType, family name) of a face, or None when it cannot be read."""
    try:
        with _open(path, index) as font:
            cmap = font.getBestCmap() or {}
            fs_type = int(font["OS/2"].fsType) if "OS/2" in font else 0
            family = font["name"].getDebugName(1) or os.path.basename(path)
            return frozenset(cmap), fs_type, family
    except Exception:  # noqa: BLE001
        return None


def _usable(path: str, index: int, chars: str) -> FontFile | None:
    info = _face_info(path, index)
    if info is None:
        return None
    cover, fs_type, family = info
    if fs_type & (FS_TYPE_RESTRICTED | FS_TYPE_NO_SUBSETTING):
        return None  # the licence bits forbid embedding a subset
    if all(ord(ch) in cover for ch in chars):
        return FontFile(path=path, index=index, family=family)
    return None


def _preferred_index(path: str, n: int) -> list[int]:
    """Face order in a collection: the Simplified Chinese face first (team names are mostly Chinese)."""
    order = list(range(n))
    for i in range(n):
        info = _face_info(path, i)
        if info and (" SC" in info[2] or info[2].endswith("SC")):
            return [i] + [j for j in order if j != i]
    return order


def _candidate_paths(dirs: Iterable[str]) -> list[str]:
    found: dict[str, str] = {}
    for d in dirs:
        root = os.path.expanduser(d)
        if not os.path.isdir(root):
            continue
        for path in glob.glob(os.path.join(root, "**", "*"), recursive=True):
            base = os.path.basename(path)
            if base in CJK_CANDIDATES and base not in found:
                found[base] = path
    return [found[b] for b in CJK_CANDIDATES if b in found]


def _fontconfig_paths(chars: str) -> list[str]:
    """Files fontconfig lists as covering ``chars`` (empty without fc-list)."""
    exe = shutil.which("fc-list")
    if not exe or not chars:
        return []
    charset = " ".join(f"{ord(c):x}" for c in chars[:64])
    try:
        out = subprocess.run([exe, f":charset={charset}", "file"], capture_output=True, text=True,
                             timeout=20, check=False).stdout
    except (OSError, subprocess.SubprocessError):
        return []
    paths = sorted({line.split(":")[0].strip() for line in out.splitlines() if line.strip()})
    return [p for p in paths if p.lower().endswith((".ttf", ".otf", ".ttc", ".otc"))]


@functools.lru_cache(maxsize=32)
def find_font(text: str, dirs: tuple[str, ...] = FONT_DIRS) -> FontFile | None:
    """An installed font face covering every non-ASCII character of ``text`` that may be embedded.

    Returns None when ``text`` is plain ASCII or no such font is installed.
    """
    chars = needs_font(text)
    if not chars:
        return None
    seen: set[str] = set()
    for path in _candidate_paths(dirs) + _fontconfig_paths(chars):
        if path in seen:
            continue
        seen.add(path)
        for index in _preferred_index(path, _faces(path)):
            hit = _usable(path, index, chars)
            if hit is not None:
                return hit
    return None


def subset_font(font: FontFile, text: str) -> tuple[bytes, str]:
    """The glyphs of ``text`` (plus ASCII) cut out of ``font``: (sfnt bytes, CSS format "opentype" or
    "truetype").

    The copyright and licence name records are kept (``KEEP_NAME_IDS``), as the SIL OFL asks.
    """
    from fontTools import subset

    with _open(font.path, font.index) as tt:
        return _subset(tt, text, subset)


def _subset(tt: Any, text: str, subset: Any) -> tuple[bytes, str]:
    import io

    options = subset.Options()
    options.name_IDs = list(KEEP_NAME_IDS)
    options.name_languages = ["*"]
    options.notdef_outline = True
    options.layout_features = []  # plain glyphs: names need no ligatures or vertical forms (65 kB -> 9 kB)
    options.hinting = False
    options.desubroutinize = True
    sub = subset.Subsetter(options)
    sub.populate(unicodes=sorted({ord(c) for c in text} | set(range(0x20, 0x7F))))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sub.subset(tt)
    buf = io.BytesIO()
    tt.flavor = None
    tt.save(buf)
    fmt = "opentype" if "CFF " in tt or "CFF2" in tt else "truetype"
    return buf.getvalue(), fmt


# ---------------------------------------------------------------------------------------------- matplotlib
@functools.lru_cache(maxsize=8)
def _mpl_default_cover(family: str) -> frozenset[int]:
    from matplotlib import font_manager

    path = font_manager.findfont(font_manager.FontProperties(family=family), fallback_to_default=True)
    info = _face_info(path, 0)
    return info[0] if info else frozenset(range(0x20, 0x7F))


_warned: set[str] = set()


def matplotlib_text(text: str, family: str = "monospace") -> tuple[str, list[str] | str]:
    """(text, font family list) that draws ``text`` in matplotlib without missing-glyph warnings.

    When ``family``'s font lacks some characters, an installed font that has them is registered with
    matplotlib and added as a fallback family (matplotlib >= 3.6 falls back glyph by glyph). When none is
    installed, those characters become "?" and one warning per run says how to get a font.
    """
    cover = _mpl_default_cover(family)
    missing = "".join(sorted({c for c in text if ord(c) not in cover and c not in "\n\t"}))
    if not missing:
        return text, family
    font = find_font(missing)
    if font is not None:
        from matplotlib import font_manager

        try:
            font_manager.fontManager.addfont(font.path)
            name = font_manager.FontProperties(fname=font.path).get_name()
            mpl_cover = _face_info(font.path, 0)
            if mpl_cover and all(ord(c) in mpl_cover[0] for c in missing):
                return text, [family, name]
        except Exception:  # noqa: BLE001  (a font matplotlib cannot load: fall through to '?')
            pass
    if missing not in _warned:
        _warned.add(missing)
        warnings.warn(
            f"no installed font has the characters {missing!r} (team names); drawing '?' instead. Install a "
            "CJK font (Debian: apt-get install fonts-noto-cjk) to draw them",
            RuntimeWarning,
            stacklevel=2,
        )
    return "".join("?" if c in missing else c for c in text), family
