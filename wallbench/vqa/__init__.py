"""The embodied VQA benchmark: questions generated from the task scenes, each with its truth read
from the simulator at that instant, and a scorer that needs no language-model judge.

Data flow: :mod:`catalog` (what every pool object is) -> :mod:`scene` (the truth of one frame)
-> :mod:`generate` (expert episodes, sampled frames, questions) -> :mod:`dataset` (JSONL +
images on disk) -> :mod:`models` (who answers) -> :mod:`score` (answers against truth) ->
:mod:`report`. :mod:`grammar` (the subtask grammar) and :mod:`answers` (the answer format) are
shared by the generator, the models and the scorer.
"""
