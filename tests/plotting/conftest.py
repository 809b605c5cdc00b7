"""The plotting tests draw headless, with Matplotlib's Agg backend."""

import matplotlib

matplotlib.use("Agg")
