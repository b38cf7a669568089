#!/usr/bin/env python3
"""Build the QGIS plugin zip: dist/profileshift_qgis-<version>.zip.

The zip holds one top folder, ``profileshift_qgis/`` (the installed plugin's
folder name; it must differ from the pip package's import name
``profileshift``), containing the root ``__init__.py``, ``LICENSE``,
``metadata.txt``, ``core/`` (Python files and its data), ``plugin/`` and
``resources/``.  Tests, caches and dot files stay out (the repository's bench/,
docs/ and tools/ are not walked).
The version comes from metadata.txt.  Standard library only; the archive is
reproducible (sorted entries, fixed timestamps).

Usage: python3 tools/build_plugin_zip.py [--out-dir DIR]
"""

import argparse
import configparser
import os
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOP_FOLDER = "profileshift_qgis"
TOP_FILES = ("__init__.py", "LICENSE", "metadata.txt")
TOP_DIRS = ("core", "plugin", "resources")
EXCLUDED_DIRS = {"__pycache__", "tests", "test", "build", "dist"}   # inside core/, plugin/, resources/
EXCLUDED_SUFFIXES = (".pyc", ".pyo", ".orig", ".rej", ".swp", "~")
ZIP_DATE = (2020, 1, 1, 0, 0, 0)


def read_metadata(root=ROOT):
    """The [general] section of metadata.txt as a dict (keys as written)."""
    parser = configparser.ConfigParser(interpolation=None)
    parser.optionxform = str
    with open(root / "metadata.txt", encoding="utf-8") as handle:
        parser.read_file(handle)
    return dict(parser.items("general"))


def _wanted(relative):
    parts = relative.parts
    if any(part.startswith(".") for part in parts):
        return False
    if any(part in EXCLUDED_DIRS or part.endswith(".egg-info") for part in parts[:-1]):
        return False
    if parts[-1].endswith(EXCLUDED_SUFFIXES):
        return False
    if parts[0] == "core":
        # core/: its Python files, and the data it ships (core/data/...).
        return parts[-1].endswith(".py") or (len(parts) > 2 and parts[1] == "data")
    return True


def plugin_files(root=ROOT):
    """Paths (relative to root) of the files that go into the zip, sorted."""
    files = [Path(name) for name in TOP_FILES]
    for top in TOP_DIRS:
        for dirpath, dirnames, filenames in os.walk(root / top):
            dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d not in EXCLUDED_DIRS)
            for filename in filenames:
                relative = (Path(dirpath) / filename).relative_to(root)
                if _wanted(relative):
                    files.append(relative)
    missing = [str(f) for f in files if not (root / f).is_file()]
    if missing:
        raise FileNotFoundError("plugin files missing: " + ", ".join(missing))
    return sorted(files, key=lambda p: p.as_posix())


def _entry(name, is_dir):
    info = zipfile.ZipInfo(name, date_time=ZIP_DATE)
    info.create_system = 3  # unix, so the permission bits below are honoured
    info.external_attr = ((0o40755 if is_dir else 0o100644) << 16) | (0x10 if is_dir else 0)
    info.compress_type = zipfile.ZIP_STORED if is_dir else zipfile.ZIP_DEFLATED
    return info


def build_zip(out_dir=None, root=ROOT):
    """Write the plugin zip into out_dir (default: <root>/dist); return its path."""
    root = Path(root)
    version = read_metadata(root)["version"].strip()
    out_dir = Path(out_dir) if out_dir is not None else root / "dist"
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / "{}-{}.zip".format(TOP_FOLDER, version)
    files = plugin_files(root)
    # The top folder comes first: the plugins.qgis.org validator takes the
    # package name from the zip's first entry.
    folders = {TOP_FOLDER + "/"}
    for relative in files:
        for parent in list(relative.parents)[:-1]:
            folders.add("{}/{}/".format(TOP_FOLDER, parent.as_posix()))
    tmp = target.with_name(target.name + ".part")
    with zipfile.ZipFile(tmp, "w") as archive:
        for folder in sorted(folders):
            archive.writestr(_entry(folder, True), b"")
        for relative in files:
            data = (root / relative).read_bytes()
            archive.writestr(_entry("{}/{}".format(TOP_FOLDER, relative.as_posix()), False), data)
    os.replace(tmp, target)
    return target


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", default=None, help="output folder (default: dist/ at the repository root)")
    args = parser.parse_args(argv)
    target = build_zip(args.out_dir)
    with zipfile.ZipFile(target) as archive:
        count = sum(1 for name in archive.namelist() if not name.endswith("/"))
    print("{} ({} files, {} bytes)".format(target, count, target.stat().st_size))
    return 0


if __name__ == "__main__":
    sys.exit(main())
