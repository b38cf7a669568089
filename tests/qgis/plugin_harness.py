"""Helpers of the QGIS plugin suite (no qgis import here; conftest.py has the
fixtures).  Test modules import from here: ``from plugin_harness import ...``."""

import os
import shutil
import subprocess
import sys
import zipfile
from collections import namedtuple
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PLUGIN_NAME = "profileshift_qgis"  # the zip's top folder: the installed plugin's name
PROVIDER_ID = "profileshift"

QgisProfile = namedtuple("QgisProfile", "config_dir profile_dir plugins_dir plugin_dir")


def build_zip(out_dir):
    """Build the plugin zip with tools/build_plugin_zip.py; return its Path."""
    tools = str(ROOT / "tools")
    sys.path.insert(0, tools)
    try:
        import build_plugin_zip
    finally:
        sys.path.remove(tools)
    return build_plugin_zip.build_zip(out_dir)


def make_profile(config_dir, zip_path, enabled=True):
    """Lay out a QGIS config folder (what QGIS_CUSTOM_CONFIG_PATH names) with
    the plugin zip unpacked into its default profile's python/plugins; with
    ``enabled``, QGIS3.ini enables the plugin as the Plugin Manager (or
    ``qgis_process plugins enable``) would."""
    config_dir = Path(config_dir)
    profile_dir = config_dir / "profiles" / "default"
    plugins_dir = profile_dir / "python" / "plugins"
    plugins_dir.mkdir(parents=True)
    with zipfile.ZipFile(zip_path) as archive:
        archive.extractall(plugins_dir)
    settings_dir = profile_dir / "QGIS"
    settings_dir.mkdir(parents=True)
    if enabled:
        (settings_dir / "QGIS3.ini").write_text("[PythonPlugins]\n%s=true\n" % PLUGIN_NAME)
    return QgisProfile(config_dir, profile_dir, plugins_dir, plugins_dir / PLUGIN_NAME)


def qgis_process_command():
    """argv prefix that runs qgis_process (Debian package 'qgis').

    Debian's /usr/bin/qgis_process is a shell wrapper that passes QGIS_OPTS
    from /etc/default/qgis (``--noversioncheck``, an option of the desktop
    app only), so every command fails with "Command --noversioncheck not
    known!"; the real binary beside it is ``qgis_process.bin``.
    """
    found = shutil.which("qgis_process")
    if found is None:
        raise RuntimeError("qgis_process not found: install Debian's 'qgis' package (bash run.sh test does)")
    binary = found + ".bin"
    return [binary] if os.access(binary, os.X_OK) else [found]


def run_qgis_process(args, config_dir, timeout=300):
    """Run qgis_process ARGS on the QGIS config folder config_dir."""
    env = dict(os.environ)
    env["QGIS_CUSTOM_CONFIG_PATH"] = str(config_dir)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    return subprocess.run(
        qgis_process_command() + [str(arg) for arg in args],
        env=env,
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        universal_newlines=True,
        timeout=timeout,
    )
