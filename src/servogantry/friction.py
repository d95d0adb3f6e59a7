"""``servogantry.friction``: the friction module :mod:`servogantry.models.friction` under
its short public name (as ``os.path`` is ``posixpath``): one module, two names, no copy.

Importing this name puts the friction module itself in its place.
"""

import sys

from servogantry.models import friction

sys.modules[__name__] = friction
