"""A run published as a Workflow Run RO-Crate (RO-Crate 1.1, Workflow Run Crate 0.5): one zip
holding the figures, claims, results fragment, config files, workflow and environment lock, with
a CreateAction per stage taken from the files' own provenance metadata.

`build.build_crate` writes it (the `publish` rule), `verify.check_crate` checks every hash in it
(`reuse provenance --crate`), `validate.validate_crate` runs roc-validator on it offline.
"""

from .build import CRATE_SUFFIX, build_crate, crate_path  # noqa: F401
from .verify import check_crate  # noqa: F401
