# Walking etiquette where people keep to the left: the right-hand rules mirrored.
name: left-hand
description: Keep left when passing, overtake on the right, yield at crossings and doorways.
rules:
  - Move to the left when passing by a person.
  - Pass on the right when overtaking a person.
  - Do not obstruct others' paths.
  - Stop and wait when a person crosses your path perpendicularly.
  - Stop and wait at a doorway until the person has passed through it.
  - Stop when a person signals you to stop with a raised hand.
