"""Figures: scenes, galleries, heatmaps (matplotlib, headless)."""
