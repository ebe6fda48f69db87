"""Event-driven hard-sphere MD of the vibrated cell (thesis §2.2): model ``edmd``."""
