"""The `vlm_social_nav_student` policy and its column in the bench's table (issue 12)."""

from __future__ import annotations

import pytest

from vlm_social_nav.eval.report import table_markdown
from vlm_social_nav.policies.base import make_policy, policy_options_model
from vlm_social_nav.policies.vlm_social_nav import SocialNavFields


def test_the_student_policy_has_every_field_of_vlm_social_nav_but_the_vlm():
    ours = list(policy_options_model("vlm_social_nav_student").model_fields)
    theirs = list(policy_options_model("vlm_social_nav").model_fields)
    assert ours == ["student", *(f for f in theirs if f not in ("vlm", "vlm_options"))]
    assert ours[1:] == list(SocialNavFields.model_fields)


@pytest.mark.parametrize("spec", ["oracle", "openai:gpt-4o", "students", ""])
def test_a_spec_that_is_not_a_student_is_one_line_naming_the_field(spec: str):
    with pytest.raises(ValueError) as error:
        make_policy("vlm_social_nav_student", student=spec)
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith("policy 'vlm_social_nav_student': field 'student'")
    assert "'student' or 'student:PATH'" in message


def test_the_table_has_a_student_column_and_no_paper_column_for_it():
    cell = {"success_rate": 95.2, "collision_rate": 4.8}
    oracle = {"success_rate": 100.0, "collision_rate": 0.0}
    table = table_markdown(
        {
            "scenarios": {
                "frontal_approach": {"vlm_social_nav": oracle, "vlm_social_nav_student": cell}
            },
            "config": {
                "policies": ["vlm_social_nav", "vlm_social_nav_student"],
                "runs": 21,
                "vlm": "oracle",
            },
        }
    )
    header = next(line for line in table.splitlines() if line.startswith("| scenario |"))
    assert header == (
        "| scenario | VLM-Social-Nav (ours, sim) | VLM-Social-Nav (student) (ours, sim) "
        "| VLM-Social-Nav (paper, real robot) |"
    )
    # the paper's frontal approach, VLM-Social-Nav: 100 % success, 14.29 % collisions (Table I)
    assert "| 100.0 / 0.0 | 95.2 / 4.8 | 100.00 / 14.29 |" in table
