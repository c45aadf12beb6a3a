"""Experiment programmes over train.py: the shipped networks (pretrained), see README.md."""
