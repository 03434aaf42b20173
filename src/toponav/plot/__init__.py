"""Pictures. The only package that imports matplotlib; always the non-interactive Agg backend."""

import matplotlib as mpl

mpl.use("Agg")
