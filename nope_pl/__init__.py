"""nope_pl: NOPE (Novel Object Pose Estimation from a single image) with Kornia and Lightning.

Data flow: geometry -> render -> data -> models -> retrieval -> metrics -> lit -> cli.
"""

__version__ = "0.1.0"
