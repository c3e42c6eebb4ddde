"""Synthetic data for the ZPT Workbook: Anny bodies, poses and motion clips, and datasets."""
