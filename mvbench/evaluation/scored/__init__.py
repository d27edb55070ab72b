"""Scored detections: AP and the threshold curve, their matching, the threshold protocol, nuScenes' AP, and their part of ``mvbench eval``."""
