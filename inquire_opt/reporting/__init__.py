"""The reporting layer: tables and figures from saved records (it sits above :mod:`inquire_opt.running`).

- :mod:`.curves`: records -> per (condition, agent) unit x query matrices, the cost
  step function, mean and spread over units, and the AUCs of distance, performance and cost;
- :mod:`.ordering`: the order of conditions and agents in tables and figures;
- :mod:`.tables`: the AUC tables beside the paper's values (``auc.csv``, ``auc.md``);
- :mod:`.style`, :mod:`.figures`, :mod:`.heatmaps`: the figures (Figs. 1-3);
- :mod:`.folders`: reading run and campaign folders back;
- :mod:`.report`: writing a folder's tables and figures;
- :mod:`.states`, :mod:`.robustness_report`: the state-selection and robustness studies' own
  tables and figures.

Nothing is imported here, so ``import inquire_opt`` does not load matplotlib.
"""
