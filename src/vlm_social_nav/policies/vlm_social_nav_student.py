"""The `vlm_social_nav_student` policy: VLM-Social-Nav advised by the distilled student.

The same loop as `vlm_social_nav` (detector -> advisor -> DWA with the social critic), with
the `student` backend answering instead of a VLM: a small CNN trained on a teacher's answers
(`vsn distill`, docs/distill.md) that reads the camera frame and the prompt. It is its own
policy, not a `--vlm` value, so that the bench runs it beside the oracle-advised
`vlm_social_nav` as one more column ("VLM-Social-Nav (student)"): the bench's `--vlm` applies
to policies with a `vlm` field, and this one has `student` instead.

The camera is rendered only when the advisor asks (`Observation.image()` is lazy): at query
moments, as on a robot.
"""

from __future__ import annotations

from pydantic import ConfigDict, Field, field_validator

from vlm_social_nav.finite import FiniteModel
from vlm_social_nav.policies.base import register_policy
from vlm_social_nav.policies.vlm_social_nav import (
    SocialNavFields,
    VLMSocialNavOptions,
    VLMSocialNavPolicy,
)


class StudentFields(FiniteModel):
    model_config = ConfigDict(extra="forbid")

    student: str = Field(
        "student",
        description="the student backend spec: 'student' (default: the packaged weights, "
        "made by `make student`) or 'student:PATH' (a weights file of `vsn distill train`)",
    )

    @field_validator("student")
    @classmethod
    def _a_student(cls, value: str) -> str:
        if value.partition(":")[0] != "student":
            raise ValueError(f"{value!r} is not a student spec: 'student' or 'student:PATH'")
        return value


class VLMSocialNavStudentOptions(SocialNavFields, StudentFields):
    """Options of `vlm_social_nav_student`: `student` and every field of `vlm_social_nav`
    but its `vlm` and `vlm_options`."""

    model_config = ConfigDict(extra="forbid")


@register_policy("vlm_social_nav_student", options=VLMSocialNavStudentOptions)
class VLMSocialNavStudentPolicy(VLMSocialNavPolicy):
    """VLMSocialNavPolicy with `vlm` set to the options' `student` spec."""

    name = "vlm_social_nav_student"

    def __init__(self, options: VLMSocialNavStudentOptions | None = None) -> None:
        options = options if options is not None else VLMSocialNavStudentOptions()
        shared = {name: getattr(options, name) for name in SocialNavFields.model_fields}
        super().__init__(VLMSocialNavOptions(vlm=options.student, **shared))
