# Walking etiquette where people keep to the right (the paper's Fig. 3 and its public port).
name: right-hand
description: Keep right when passing, overtake on the left, yield at crossings and doorways.
rules:
  - Move to the right when passing by a person.
  - Pass on the left when overtaking a person.
  - Do not obstruct others' paths.
  - Stop and wait when a person crosses your path perpendicularly.
  - Stop and wait at a doorway until the person has passed through it.
  - Stop when a person signals you to stop with a raised hand.
