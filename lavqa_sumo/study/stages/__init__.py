"""The stages of one step of a trial, each a small object with one job and its own state.

:func:`lavqa_sumo.study.trial.run_trial` builds them from its :class:`~lavqa_sumo.study.trial.TrialConfig`
and runs them in this order every step:

1. :class:`~lavqa_sumo.study.stages.sense.Sense`: read the world; the ego, the designated obstacle and
   every other road user, and the noisy observations of those the ego's sensors see;
2. :class:`~lavqa_sumo.study.stages.judge.Judge`: contacts and near misses on the true footprints,
   SUMO's own collision reports;
3. :class:`~lavqa_sumo.study.stages.track.Track`: the EKFs (one per road user in sensor range);
4. :class:`~lavqa_sumo.study.stages.assess.Assess`: LICP (and TTC) as the trial records them and as
   the method asks for them (a :class:`~lavqa_sumo.decision.methods.Scene`);
5. :class:`~lavqa_sumo.study.stages.record.Record`: the time series of the trial;
6. :class:`~lavqa_sumo.study.stages.decide.Decide`: the decision method (and its remote operator)
   chooses the plan;
7. :class:`~lavqa_sumo.study.stages.act.Act`: the ego's longitudinal controller and the command to
   the simulator.

A method or a variant plugs in through the method registry (:mod:`lavqa_sumo.decision.methods`, what
:class:`Decide` runs) or a controller (what :class:`Act` runs), never through the loop.
"""

from lavqa_sumo.study.stages.act import Act
from lavqa_sumo.study.stages.assess import Assess
from lavqa_sumo.study.stages.decide import Decide
from lavqa_sumo.study.stages.judge import Judge
from lavqa_sumo.study.stages.record import Record
from lavqa_sumo.study.stages.sense import OBSTACLE_ID, Sense, Sensed
from lavqa_sumo.study.stages.track import Track, Tracks

__all__ = ["Act", "Assess", "Decide", "Judge", "Record", "Sense", "Sensed", "Track", "Tracks", "OBSTACLE_ID"]
