# Reasons found for claims that do not hold, shown in docs/results.md next to the failing row
# (only while it fails). Key: a claim id ("C6") or an id and its subject as in the claims table
# ("C3 cube → ball"). Say what was measured to find the cause, and how to measure it again.
C7: >
  The simulated cube gives reuse no side to copy. In the paper's Fig. 7 the cube's effects lean
  to the left; here the directions of the cube's salient effects are spread almost evenly: their
  mean resultant length (the row's "side bias": 0 no preferred direction, 1 all one way) was
  0.03 to 0.16 in EXPLORE runs of seeds 0-2 with the default learner
  (`reuse explore --task cube --seed R`). Without a lean in the source, the reused commands
  cannot pull the ball's effects toward one side, and the difference of the two energy distances
  changes sign from one repetition to the next (seeds 0-2: -0.04, +0.04, -0.04).
