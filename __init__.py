"""QGIS plugin entry point of profileshift.

The repository root is the plugin folder.  QGIS imports this package under
whatever name its folder has (``profileshift_qgis`` when installed from the
zip), so everything below is reached through relative imports; the pure-Python
core travels with it as the sibling subpackage ``core``.

Nothing is imported at module level: importing this file must stay cheap and
must not need qgis (pytest may import it as a package when it walks up from
the tests).
"""


def classFactory(iface):  # noqa: N802 (QGIS's name)
    """Return the plugin object; called by QGIS (and qgis_process) on load."""
    # "from .plugin import plugin_main" (not "from .plugin.plugin_main import
    # ...") lets qgis.utils record the plugin subpackage too, so that
    # unloading the plugin drops it and a reload starts clean.
    from .plugin import plugin_main

    return plugin_main.ProfileShiftPlugin(iface)
