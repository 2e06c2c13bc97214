"""vvtlab.plants (under construction; see the issue that builds it)."""

__all__: list[str] = []
