"""Powering (issue 28 item 6): resistance -> required thrust -> the behind-hull shaft speed
(a differentiable root find) -> thrust identity, efficiencies and powers.

* :mod:`~diffprop.powering.root`: the scalar root finds (concrete TOMS 748, and the traced
  secant differentiated by the implicit function theorem);
* :mod:`~diffprop.powering.bookkeeping`: eta_O, eta_R, eta_B, eta_H, eta_D, PE, PD, PB;
* :mod:`~diffprop.powering.table`: the concrete driver of one condition at one speed;
* :mod:`~diffprop.powering.function`: the differentiable design -> powering function.

Imports hull, bem and fluid; nothing below it imports it.
"""
