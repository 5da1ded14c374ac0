# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Berkeley Humanoid (16 kg, 12 leg joints; MuJoCo Playground's MJCF with collisions on the feet only) as a
# bare description file: run make_bare_models.py first. One tactic, walk's defaults: the humanoid-scale
# robot of the legged-actuation issue. It stands under the PD hold from its found pose at zero action,
# and often falls within a second or two once the reset noise (0.1 rad) moves its joints: it has to balance.
name: berkeley_humanoid_1p
robot: {mjcf: berkeley_humanoid.xml, task: walk}
tactics:
  - {name: body, actuators: [".*"]}
