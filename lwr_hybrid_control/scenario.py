"""What the experiment runner (``python -m lwr_hybrid_control.experiment``) needs of an experiment
that lives in a module of its own (transitions, insertion, invariance): its name, title and
simulated duration, how to run it and its key figures in one line. The Sec. V experiments are
``experiment.Experiment``; these are not force or filter experiments of that evaluation
(``is_force`` False, no ``filtered_axis``)."""
import dataclasses


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    duration: float                  # s of simulated time (the runner's progress bar)
    is_force: bool = False
    filtered_axis: int = None

    def run(self, context, output_dir=None, progress=None):
        """Run it; returns (metrics, problems) like experiment.run."""
        raise NotImplementedError

    @staticmethod
    def key_figures(metrics):
        """The metrics' key figures as one line of the runner's summary."""
        raise NotImplementedError
