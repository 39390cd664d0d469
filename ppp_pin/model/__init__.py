"""Report sections 1-5 of any serial robot: the symbolic derivation (:mod:`.symbolic`, its
notation :mod:`.notation`, its time bound :mod:`.bounded`), the sections as data
(:mod:`.info`, with the tables of :mod:`.tables`) and as text (:mod:`.text`).

Nothing is imported here: sympy is loaded only by the modules that need it.
"""
