"""`python -m granpois.thesis`: writes docs/THESIS.md (see granpois.thesis.report)."""

import sys

from .report import main

sys.exit(main())
