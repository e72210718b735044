"""What "salient" means: the marker touched the object (docs/method.md section 5.1).

Effects carry saliency 0 or 1; anything at or above one half counts as contact, so an
interpolated or averaged saliency (a model's prediction, a grid cell boundary) is read the same
way everywhere.
"""

from __future__ import annotations

import numpy as np

SALIENT_FROM = 0.5


def salient(saliency):
    """True where the saliency value means contact (scalar or array)."""
    return np.asarray(saliency) >= SALIENT_FROM
