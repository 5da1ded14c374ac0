# yaml-language-server: $schema=../../../specs/bsn-spec.schema.json
# Go1 (MuJoCo Menagerie, via the playground wheel) as a bare description file: run make_bare_models.py first.
# walk's defaults with the trot generator (task.gait: trot): the feet lift in diagonal pairs, 15% of the
# standing height, twice a second, and the policy's actions add to the generator's set points. At zero
# action Go1 trots in place for the whole episode (drifting back about 5.6 m in 50 s); going forward is
# for the policy to learn.
name: go1_1p_trot
robot:
  mjcf: go1.xml
  task: {name: walk, gait: trot}
train: {algorithm: crossq}
tactics:
  - {name: body, actuators: [".*"]}
