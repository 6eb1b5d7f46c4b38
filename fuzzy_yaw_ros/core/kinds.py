"""The model kinds by name: the one registry that `fit`, model files and the benchmark use.

A new kind is a YawModel subclass with its own `kind`, added here.
"""

from .mamdani import MamdaniYaw
from .sugeno import SugenoYaw

MODEL_KINDS = {cls.kind: cls for cls in (SugenoYaw, MamdaniYaw)}
