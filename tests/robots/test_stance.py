"""`measure_stance` against a hand-built model with known numbers, and against the G1's
hand-read ones."""

import mujoco
import pytest

from faststair.robots.stance import joint_qpos, measure_stance

# A 10 kg box base at z = 1 on two massless legs: each a slide joint along z (default length
# 0.8 m below the base), ending in a 2 kg 0.2 m x 0.1 m x 0.02 m sole box, feet 0.3 m apart.
TOY = """
<mujoco>
  <worldbody>
    <body name="base" pos="0 0 1">
      <freejoint/>
      <geom type="box" size="0.1 0.1 0.1" mass="10"/>
      <body name="left_leg" pos="0 0.15 0">
        <joint name="left_len" type="slide" axis="0 0 -1"/>
        <body name="left_foot" pos="0 0 -0.8">
          <geom name="left_sole" type="box" size="0.1 0.05 0.01" pos="0.02 0 0" mass="2"/>
          <site name="left_site" pos="0.02 0 -0.01"/>
        </body>
      </body>
      <body name="right_leg" pos="0 -0.15 0">
        <joint name="right_len" type="slide" axis="0 0 -1"/>
        <body name="right_foot" pos="0 0 -0.8">
          <geom name="right_sole" type="box" size="0.1 0.05 0.01" pos="0.02 0 0" mass="2"/>
          <site name="right_site" pos="0.02 0 -0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def measure_toy(joint_pos):
  model = mujoco.MjModel.from_xml_string(TOY)
  return measure_stance(
    model,
    joint_pos,
    base_body="base",
    foot_sites=("left_site", "right_site"),
    sole_geoms=("left_sole", "right_sole"),
  )


def test_toy_model_hand_computed():
  # Legs extended by 0.1 m: soles' bottom at 1 - 0.9 - 0.01 = 0.09, base 0.91 above it.
  # CoM: (10 x 1 + 4 x 0.1) / 14 = 0.742857 -> 0.652857 above the soles.
  s = measure_toy({".*_len": 0.1})
  assert s.base_height == pytest.approx(0.91)
  assert s.com_height == pytest.approx((10 * 1.0 + 4 * 0.1) / 14 - 0.09)
  assert s.step_width == pytest.approx(0.30)
  assert s.foot_size == pytest.approx((0.20, 0.10))
  # First matching key wins; unmatched joints stay at qpos0.
  t = measure_toy({"left_len": 0.1, ".*": 0.3})
  assert t.base_height == pytest.approx(0.8 + 0.3 + 0.01)  # the right sole is the lowest


def test_joint_qpos_leaves_the_free_joint_alone():
  model = mujoco.MjModel.from_xml_string(TOY)
  q = joint_qpos(model, {".*": 0.2})
  assert list(q[:7]) == [0, 0, 1, 1, 0, 0, 0] and list(q[7:]) == [0.2, 0.2]


def test_g1_matches_its_hand_read_numbers():
  from mjlab.asset_zoo.robots.unitree_g1.g1_constants import KNEES_BENT_KEYFRAME

  from faststair.robots.registry import g1 as g1_spec

  # The planner's sole is the G1's own footprint: mjlab's seven capsules per foot (the task
  # collides with two of them, 5.6 cm of the 7.2 cm width; faststair.robots.feet).
  g1 = g1_spec(feet="capsules")
  s = measure_stance(
    g1.entity_cfg().spec_fn().compile(),
    KNEES_BENT_KEYFRAME.joint_pos,
    base_body="pelvis",
    foot_sites=g1.foot_sites,
    sole_geoms=g1.foot_geoms,
  )
  assert s.com_height == pytest.approx(g1.planner.z0, abs=0.005)
  assert s.step_width == pytest.approx(g1.planner.step_width, abs=0.005)
  assert s.foot_size == pytest.approx(g1.planner.foot_size, abs=0.01)
  assert s.base_height == pytest.approx(0.757, abs=0.002)


def test_needs_a_free_base():
  model = mujoco.MjModel.from_xml_string(
    "<mujoco><worldbody><body><joint type='hinge'/><geom size='.1'/></body></worldbody></mujoco>"
  )
  with pytest.raises(ValueError, match="free base joint"):
    measure_stance(model, {}, base_body="world", foot_sites=("a", "b"), sole_geoms=())
