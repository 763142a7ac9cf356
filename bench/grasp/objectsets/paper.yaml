version: 1
name: paper
description: >-
  The paper's experiment: 25 household objects, 15 trained and 10 novel; the hard kinds it names
  (mug, food can, game controller, tongs, squirt bottle, hammer, laundry detergent, scrub brush,
  box of cooking utensils) are spread over both sets.
objects:
  # trained: the scripted demonstrator teaches pairwise on these (4 selections each)
  - coffee-mug
  - food-can
  - soda-can
  - water-bottle
  - cereal-box
  - tea-box
  - pill-bottle
  - spice-jar
  - dish-soap
  - sponge
  - rubber-duck
  - hammer
  - scrub-brush
  - squirt-bottle
  - flashlight
  # novel: never seen in training
  - red-mug
  - spray-can
  - glass-jar
  - cracker-box
  - tape-roll
  - paper-cup
  - game-controller
  - tongs
  - detergent-bottle
  - utensil-box
