"""The pieces of a training loop that ``upn_trl.train`` (imitation) and ``upn_trl.train_rl`` (PPO)
share or that a fork's own loop reuses: the learning-rate schedule, the weight average, guarded
updates, validation and the resume check. The loops themselves stay in their entry points, where
they read whole."""
from upn_trl.training.guards import TrainingDivergedError, first_nonfinite_state, update_is_finite
from upn_trl.training.interrupt import TrainingInterruptedError, deferred_interrupt
from upn_trl.training.resume import check_resumable
from upn_trl.training.schedule import learning_rate
from upn_trl.training.validation import total_loss, validate, validation_batches, validation_name, validation_score
from upn_trl.training.weight_average import WeightAverage

__all__ = ["TrainingDivergedError", "TrainingInterruptedError", "WeightAverage", "deferred_interrupt", "check_resumable", "first_nonfinite_state", "learning_rate", "total_loss", "update_is_finite",
           "validate", "validation_batches", "validation_name", "validation_score"]
