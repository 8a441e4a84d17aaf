"""The arm and its controller on the wall clock: the link's packets (:mod:`.protocol`), a
simulated arm in its own process (:mod:`.arm`), the controller's end (:mod:`.control`), the
call for a user's own driver loop (:class:`~.driver.Driver`) and a session of the two
(:mod:`.session`, ``rbfnn arm`` and ``rbfnn control``).

Importing the package loads none of its parts; import them by name.
"""
