"""The plugin, unpacked from its zip into a QGIS profile and started through
qgis.utils as QGIS desktop does, registers its Processing provider."""

import importlib
import re
from pathlib import Path

import qgis.utils
from qgis.core import QgsApplication

from plugin_harness import PLUGIN_NAME, PROVIDER_ID


def _inside(path, folder):
    return Path(path).resolve().is_relative_to(Path(folder).resolve())


def test_plugin_runs_from_the_unpacked_zip(plugin, plugin_package, qgis_profile):
    assert PLUGIN_NAME in qgis.utils.active_plugins
    assert qgis.utils.plugins[PLUGIN_NAME] is plugin
    assert type(plugin).__name__ == "ProfileShiftPlugin"
    assert _inside(plugin_package.__file__, qgis_profile.plugin_dir)
    # The plugin carries the core as its own subpackage, not the pip package.
    core = importlib.import_module(PLUGIN_NAME + ".core")
    assert plugin_package.core is core
    assert _inside(core.__file__, qgis_profile.plugin_dir)


def test_qgis_reads_the_metadata(plugin):
    assert qgis.utils.pluginMetadata(PLUGIN_NAME, "name") == "ProfileShift"
    assert qgis.utils.pluginMetadata(PLUGIN_NAME, "hasProcessingProvider") == "yes"
    core = importlib.import_module(PLUGIN_NAME + ".core")
    assert qgis.utils.pluginMetadata(PLUGIN_NAME, "version") == core.__version__


def test_provider_is_registered(provider):
    registry = QgsApplication.processingRegistry()
    assert PROVIDER_ID in [p.id() for p in registry.providers()]
    assert provider.id() == PROVIDER_ID
    assert provider.name() == "profileshift"
    assert provider.isActive()
    assert not provider.icon().isNull()
    assert Path(provider.svgIconPath()).is_file()


def test_every_listed_algorithm_is_registered(provider, plugin_package):
    listed = plugin_package.plugin.algorithms.ALGORITHMS
    registered = {alg.name(): alg for alg in provider.algorithms()}
    assert sorted(registered) == sorted(cls().name() for cls in listed)
    for name, alg in registered.items():
        assert re.fullmatch(r"[a-z][a-z0-9_]*", name), name
        assert alg.id() == "%s:%s" % (PROVIDER_ID, name)
        assert QgsApplication.processingRegistry().algorithmById(alg.id()) is not None
        assert alg.displayName().strip(), name
        assert type(alg.createInstance()) is type(alg), name
