Measured
--------

N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs, seed 0, the changing-state condition; runs per setting as in the tables (10 runs, the paper's number). The value-stopped runs are cut from the fixed runs; the units also run directly with each rule had exactly the records of their cut (lds: 12 of 12; pizza: 12 of 12). ``benchmarks/bench_asking.py`` makes the records (``results/asking/DOMAIN/units.jsonl``), ``benchmarks/asking_report.py`` these tables and figures; ``results/asking/summary.md`` holds every column.

.. image:: /asking/stopping.png
   :width: 100%

**(a) Stopping by value.** The cost-weighted INQUIRE with the rule ``value=X`` against the same runs without it (a stopped run is the first part of its unstopped run: the same draws; here cut from it).

.. list-table:: (a) linear system (changing state)
   :header-rows: 1

   * - setting
     - runs
     - questions
     - cost spent (sd)
     - final distance (sd)
     - cost AUC 0..200
   * - fixed K = 20
     - 10
     - 20.0
     - 210 (0)
     - 0.058 (0.020)
     - 30.7
   * - value < 0.02
     - 10
     - 5.9
     - 69 (16)
     - 0.136 (0.027)
     - 36.0
   * - value < 0.01
     - 10
     - 9.7
     - 107 (10)
     - 0.109 (0.028)
     - 33.1
   * - value < 0.005
     - 10
     - 12.5
     - 135 (11)
     - 0.088 (0.021)
     - 31.6

.. list-table:: (a) pizza (changing state)
   :header-rows: 1

   * - setting
     - runs
     - questions
     - cost spent (sd)
     - final distance (sd)
     - cost AUC 0..200
   * - fixed K = 20
     - 10
     - 20.0
     - 170 (9)
     - 0.026 (0.014)
     - 23.6
   * - value < 0.02
     - 10
     - 8.5
     - 82 (16)
     - 0.062 (0.034)
     - 26.6
   * - value < 0.01
     - 10
     - 10.6
     - 98 (16)
     - 0.046 (0.014)
     - 24.8
   * - value < 0.005
     - 10
     - 11.6
     - 106 (18)
     - 0.048 (0.013)
     - 25.0

.. image:: /asking/answers.png
   :width: 100%

**(b) A teacher who declines.** Two noisy teachers, otherwise the oracle: the issue's (``skips``: ``correction.skip=0.6,demonstration.skip=0.3``) and one who declines the type INQUIRE asks most (``skips-favourite``: ``preference.skip=0.6,binary.skip=0.3``); a skipped question costs its cost.

.. list-table:: (b) linear system (changing state)
   :header-rows: 1

   * - agent
     - runs
     - skips (their cost)
     - cost spent
     - final distance (sd)
     - cost AUC 0..200
     - cost AUC 0..300
     - questions by type
   * - INQUIRE (skips)
     - 10
     - 0.6 (12)
     - 217
     - 0.055 (0.019)
     - 36.2
     - 41.7
     - demonstration 1.7, preference 18.3
   * - INQUIRE + answer model (skips)
     - 10
     - 0.6 (12)
     - 216
     - 0.057 (0.018)
     - 36.0
     - 41.7
     - demonstration 1.6, preference 18.4
   * - INQUIRE (skips-favourite)
     - 10
     - 10.5 (105)
     - 210
     - 0.107 (0.043)
     - 34.8
     - 45.6
     - demonstration 1.0, preference 19.0
   * - INQUIRE + answer model (skips-favourite)
     - 10
     - 9.2 (92)
     - 225
     - 0.101 (0.042)
     - 34.2
     - 44.6
     - binary 0.9, correction 0.1, demonstration 2.9, preference 16.1

.. list-table:: (b) pizza (changing state)
   :header-rows: 1

   * - agent
     - runs
     - skips (their cost)
     - cost spent
     - final distance (sd)
     - cost AUC 0..200
     - cost AUC 0..300
     - questions by type
   * - INQUIRE (skips)
     - 10
     - 1.1 (22)
     - 234
     - 0.023 (0.011)
     - 33.8
     - 36.3
     - demonstration 3.4, preference 16.6
   * - INQUIRE + answer model (skips)
     - 10
     - 0.6 (12)
     - 219
     - 0.019 (0.010)
     - 33.5
     - 35.5
     - demonstration 1.9, preference 18.1
   * - INQUIRE (skips-favourite)
     - 10
     - 9.8 (98)
     - 220
     - 0.057 (0.026)
     - 33.5
     - 39.3
     - demonstration 2.0, preference 18.0
   * - INQUIRE + answer model (skips-favourite)
     - 10
     - 8.1 (80)
     - 240
     - 0.060 (0.017)
     - 33.8
     - 40.1
     - binary 0.6, correction 1.6, demonstration 3.5, preference 14.3

.. image:: /asking/batches.png
   :width: 100%

**(c) Batches.** The cost-weighted INQUIRE asking B = 5 questions per update against B = 1; distance after 5, 10, 15 and 20 answers (each a batch's end), and wall time per run (selection + updates, seconds, on a machine shared with other jobs).

.. list-table:: (c) linear system (changing state)
   :header-rows: 1

   * - setting
     - runs
     - after 5
     - after 10
     - after 15
     - after 20
     - distance AUC
     - wall s per run
     - s per selection (question or batch)
   * - fixed K = 20
     - 10
     - 0.133
     - 0.105
     - 0.073
     - 0.058
     - 2.63
     - 51 + 4
     - 2.6
   * - B = 5, greedy
     - 10
     - 0.115
     - 0.101
     - 0.080
     - 0.069
     - 4.32
     - 86 + 2
     - 21.5
   * - B = 5, conditional
     - 10
     - 0.135
     - 0.119
     - 0.101
     - 0.091
     - 4.64
     - 89 + 1
     - 22.3

.. list-table:: (c) pizza (changing state)
   :header-rows: 1

   * - setting
     - runs
     - after 5
     - after 10
     - after 15
     - after 20
     - distance AUC
     - wall s per run
     - s per selection (question or batch)
   * - fixed K = 20
     - 10
     - 0.095
     - 0.043
     - 0.050
     - 0.026
     - 2.11
     - 51 + 9
     - 2.5
   * - B = 5, greedy
     - 10
     - 0.183
     - 0.130
     - 0.113
     - 0.087
     - 4.86
     - 72 + 2
     - 18.1
   * - B = 5, conditional
     - 10
     - 0.176
     - 0.113
     - 0.074
     - 0.059
     - 4.52
     - 79 + 1
     - 19.9

