"""The plugin and the pip package ``profileshift`` can live in one Python.

The plugin carries the core as its own subpackage (``profileshift_qgis.core``)
and must never reach for a ``profileshift`` package that happens to be
importable (a user who also pip-installed it, maybe another version).  A fresh
/usr/bin/python3 gets a dummy ``profileshift`` first on sys.path and imported
first, then loads the plugin through qgis.utils both ways QGIS does
(qgis_process's startProcessingPlugin, the desktop's startPlugin), imports every
plugin module, and unloads it again.
"""

import os
import subprocess
import sys
import textwrap

from plugin_harness import PLUGIN_NAME, PROVIDER_ID

SCRIPT = textwrap.dedent(
    """
    import importlib, pkgutil, sys
    dummy_dir, plugins_dir, name, provider_id = sys.argv[1:5]
    sys.path.insert(0, dummy_dir)
    import profileshift
    assert profileshift.DUMMY

    from qgis.core import QgsApplication
    import qgis.utils

    app = QgsApplication([], False)
    app.initQgis()
    registry = QgsApplication.processingRegistry()
    qgis.utils.plugin_paths.insert(0, plugins_dir)
    sys.path.append(plugins_dir)
    qgis.utils.updateAvailablePlugins()

    for start in (qgis.utils.startProcessingPlugin, qgis.utils.startPlugin):
        assert qgis.utils.loadPlugin(name), "loadPlugin"
        assert start(name), start.__name__
        assert registry.providerById(provider_id) is not None, start.__name__
        core = importlib.import_module(name + ".core")
        subpackage = importlib.import_module(name + ".plugin")
        for info in pkgutil.walk_packages(subpackage.__path__, name + ".plugin."):
            importlib.import_module(info.name)
        assert core.__file__.startswith(plugins_dir), core.__file__
        assert core is not profileshift
        assert not getattr(core, "DUMMY", False)
        theirs = sorted(m for m in sys.modules if m == "profileshift" or m.startswith("profileshift."))
        assert theirs == ["profileshift"], theirs
        assert sys.modules["profileshift"] is profileshift
        assert qgis.utils.unloadPlugin(name), "unloadPlugin"
        assert registry.providerById(provider_id) is None, "provider left after unload"
        left = [m for m in (name, name + ".plugin", name + ".plugin.plugin_main") if m in sys.modules]
        assert not left, "modules left after unload: %s" % left
    app.exitQgis()
    print("COEXIST-OK")
    """
)


def test_plugin_ignores_an_importable_profileshift_package(qgis_profile, tmp_path):
    dummy = tmp_path / "site" / "profileshift"
    dummy.mkdir(parents=True)
    (dummy / "__init__.py").write_text(
        '"""Stands for a pip-installed profileshift of another version."""\n'
        "DUMMY = True\n__version__ = '0.0.0+dummy'\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT, str(dummy.parent), str(qgis_profile.plugins_dir), PLUGIN_NAME, PROVIDER_ID],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        universal_newlines=True,
        timeout=300,
        env=dict(os.environ, QGIS_CUSTOM_CONFIG_PATH=str(tmp_path / "config")),
    )
    assert result.returncode == 0 and "COEXIST-OK" in result.stdout, result.stdout + result.stderr
