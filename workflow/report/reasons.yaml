# Reasons found for claims that do not hold, shown in docs/results.md next to the failing row
# (only while it fails). Key: a claim id ("C6") or an id and its subject as in the claims table
# ("C3 cube → ball"). Say what was measured to find the cause, and how to measure it again.
C7: >
  The simulated cube gives reuse little side to copy. In the paper's Fig. 7 the cube's effects
  lean to the left; here the directions of the cube's salient effects are spread nearly evenly:
  their mean resultant length (the row's "side bias": 0 no preferred direction, 1 all one way)
  has a median of 0.15 over the 10 EXPLORE runs of the cube (0.08 for cube45). Without a clear
  lean in the source, the reused commands cannot pull the ball's effects toward one side, and
  the difference of the two energy distances (with minus without reuse) changes sign from one
  repetition to the next: negative in 5 of 10 for cube → ball (claims.json, `values.differences`
  of the C7 row).
C3 cube → ball: &c3ball >
  The head start never closes on the ball. During K_boot the reused commands touch the target
  (98-99 % of reuse steps) where motor babbling touches about 5 %, so at t = 400 a reuse run holds
  about 250 salient effects against about 80 without reuse. After K_boot goal babbling touches in
  more than 93 % of its steps in both conditions, so both gain salient effects at the same rate
  and the gap of about 200 stays: at t = 1000, 822 against 612 salient effects and 57 200
  against 49 700 mm² of coverage (cube → ball, medians of 10 repetitions; count rows with
  saliency 1 in the run files and read coverage_mm2 in the evaluation files). The paper's ball
  runs were single hardware runs of 700 interactions, whose goal babbling did not reach this
  contact rate early.
C3 ball → ball: *c3ball
C3 ball → cube: >
  With the ball as source, the reused commands touch the cube as often as the cube's own do
  (815 against 826 salient effects at t = 1000 for ball → cube and cube → cube) but move it
  less far, so the cube target's head start in coverage is small (36 990 against 31 170 mm² at
  t = 700) and EXPLORE catches up: 45 030 against 50 100 mm² at t = 1000 (medians of 10
  repetitions, coverage_mm2 of the evaluation files). The advantage is then not significant
  over [400, 700] (p = 0.06) nor over the last 100 interactions. With the cube as its own source
  (cube → cube) the head start is 63 680 against 31 170 mm² at t = 700 and the advantage holds
  to the end.
C3 cube45 → ball45: &c3ball45 >
  As with the 25 mm ball: the reused commands touch the target in nearly every K_boot step, so
  at t = 400 a reuse run holds about 255 salient effects against about 110 without reuse, and
  goal babbling then adds salient effects at the same rate in both conditions (over 93 % contact),
  so the lead remains at t = 700: 538 against 375 salient effects and 50 800 against 43 800 mm² of
  coverage (cube45 → ball45, medians of 10 repetitions; rows with saliency 1 in the run files,
  coverage_mm2 in the evaluation files). The paper's Fig. 5 shows one hardware run per pair.
C3 ball45 → ball45: *c3ball45
C5 ball45: >
  The paper's 3 % is for the simulated 25 mm ball (section VI-B2); the 45 mm ball is a target
  1.8 times wider, so random commands hit it more often: 10.6 % here against 4.7 % for the 25 mm
  ball of the default config (motor rows with saliency 1 over all motor rows of the EXPLORE runs).
