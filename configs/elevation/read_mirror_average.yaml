# Composes with any elevation-head recipe: the exported head is READ with the mirror average
# (the predicted distributions of the reference and of its left-right flip averaged; training
# unchanged). `test` and `pose` then encode the flipped reference too. Adopted for the shipped
# protocol head by the rule in docs/results.md ("Reading the head with the mirror").
model:
  init_args:
    head: {mirror_average: true}
