"""The CLI's start-up stays light: --help imports no numpy, pyproj, geopandas or matplotlib.

(The speed itself is measured in bench/, not asserted here.)
"""

import subprocess
import sys

CODE = """
import sys
from profileshift.commands.main import main
try:
    main(['--help'])
except SystemExit:
    pass
heavy = [m for m in ('numpy', 'pyproj', 'geopandas', 'pyogrio', 'shapely', 'matplotlib')
         if m in sys.modules]
print('HEAVY:' + ','.join(heavy))
"""


def test_help_imports_nothing_heavy():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip().splitlines()[-1] == "HEAVY:", out


def test_subcommand_help_imports_nothing_heavy():
    for cmd in ("run", "demo", "epochs", "stereo", "check", "measure"):
        code = CODE.replace("main(['--help'])", f"main(['{cmd}', '--help'])")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True).stdout
        assert out.strip().splitlines()[-1] == "HEAVY:", (cmd, out)
