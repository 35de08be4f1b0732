"""A config section that names a registered component: ``type`` picks it, the other keys are its own.

The loops validate the other keys against the schema registered under that type
(:mod:`wheelsim.scenario.registry`), so a section is checked by the component it names.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict

__all__ = ["ComponentSpec"]


class ComponentSpec(BaseModel):
    """A component section: ``type`` picks the registered component, the other keys are its own."""

    model_config = ConfigDict(extra="allow")
    type: str
