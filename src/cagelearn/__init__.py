"""cagelearn: learning planar partial caging from images of objects and caging tools."""

__version__ = "0.1.0"
