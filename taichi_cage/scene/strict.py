"""The base of every scene model: unknown keys are errors (a misspelt key fails with its YAML
path), no infinities or NaNs, and assignments are validated too."""

from pydantic import BaseModel, ConfigDict


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_assignment=True)
