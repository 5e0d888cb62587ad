"""What drives the system: sines, base-displacement sines, multitone signals."""

from .signals import BaseSine as BaseSine
from .signals import Excitation as Excitation
from .signals import InputSpectrum as InputSpectrum
from .signals import Multitone as Multitone
from .signals import Sine as Sine

__all__ = ["BaseSine", "Excitation", "InputSpectrum", "Multitone", "Sine"]
