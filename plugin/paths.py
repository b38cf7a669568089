"""Where the plugin's files are, whatever its folder is named."""

import os

__all__ = ["PLUGIN_DIR", "ICON_PATH", "STYLE_DIR"]

PLUGIN_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ICON_PATH = os.path.join(PLUGIN_DIR, "resources", "icon.svg")
STYLE_DIR = os.path.join(PLUGIN_DIR, "core", "data", "styles")
