"""
Coverbal native core: BVH I/O, speech features, CRF, GPDM, gesture synthesis
"""
from __future__ import annotations
import numpy
import pybind11_stubgen.typing_ext
import typing
__all__: list[str] = ['ActivityConfig', 'AnnotationConfig', 'AugmentConfig', 'BeatWarpConfig', 'Cancelled', 'CrfModel', 'CrfTrainConfig', 'DECODINGS', 'DEFAULT_EARLY_STOPPING_POSES', 'EarlyStoppingRule', 'FeatureConfig', 'GESTURE_AMOUNT_MAX', 'GESTURE_AMOUNT_MIN', 'GenerateOptions', 'GlottalConfig', 'GpKernel', 'GpdmConfig', 'GpdmModel', 'GpdmValidation', 'InputError', 'LatentPredictor', 'LbfgsParams', 'MAX_SAMPLE_MAGNITUDE', 'Model', 'Motion', 'ObservationConfig', 'PitchConfig', 'PoseConfig', 'PredictorConfig', 'SEND_MARGIN_S', 'SILENT_INPUT_S', 'SOUND_INPUT_BUILT', 'STREAM_PRESETS', 'SoundInput', 'StreamSession', 'SynthesisConfig', 'TensenessCalibration', 'TrainOptions', 'active_speech_power', 'annotate', 'annotate_bvh', 'annotation_schemes', 'audio_file_info', 'build_segment_table', 'compute_features', 'compute_features_samples', 'crf_train', 'decode_synthesis', 'degrade_samples', 'format_bvh', 'generate', 'generate_from_labels', 'generate_samples', 'input_devices', 'join_generated_runs', 'latent_path_statistics', 'latent_step_statistics', 'load_model', 'local_rotations', 'motion_from_pose_vectors', 'motion_from_poses', 'parse_bvh', 'pose_vectors', 'principal_axes', 'read_audio', 'read_bvh', 'resample', 'resample_latent', 'reverberation_time', 'room_impulse_response', 'speech_labels', 'stream_speech_labels', 'synth_transition', 'synthesize', 'train_gpdm', 'train_latent_predictor', 'train_model', 'world_positions', 'world_rotations', 'write_bvh']
class InputError(ValueError):
    pass
class Cancelled(KeyboardInterrupt):
    pass
class LbfgsParams:
    """
    L-BFGS settings (learn/optim/lbfgs.h); every stopping rule explicit
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> LbfgsParams:
        ...
    def __deepcopy__(self, memo: dict) -> LbfgsParams:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def gradient_tolerance(self) -> float:
        """
        stop when ||g||_inf <= tol * max(1, ||x||_inf)
        """
    @gradient_tolerance.setter
    def gradient_tolerance(self, arg0: float) -> None:
        ...
    @property
    def history(self) -> int:
        """
        (s, y) pairs kept
        """
    @history.setter
    def history(self, arg0: int) -> None:
        ...
    @property
    def max_evaluations(self) -> int:
        """
        hard cap on objective evaluations (line-search trials included); 0 = max(10, 5 x max_iterations)
        """
    @max_evaluations.setter
    def max_evaluations(self, arg0: int) -> None:
        ...
    @property
    def max_iterations(self) -> int:
        """
        hard cap on iterations
        """
    @max_iterations.setter
    def max_iterations(self, arg0: int) -> None:
        ...
    @property
    def max_line_search(self) -> int:
        """
        trials per line search
        """
    @max_line_search.setter
    def max_line_search(self, arg0: int) -> None:
        ...
    @property
    def max_step(self) -> float:
        """
        longest step tried
        """
    @max_step.setter
    def max_step(self, arg0: float) -> None:
        ...
    @property
    def past(self) -> int:
        """
        iterations in the relative-decrease window
        """
    @past.setter
    def past(self, arg0: int) -> None:
        ...
    @property
    def relative_decrease(self) -> float:
        """
        stop when f fell less than this * max(|f|, 1) over `past` iterations
        """
    @relative_decrease.setter
    def relative_decrease(self, arg0: float) -> None:
        ...
    @property
    def wolfe_c1(self) -> float:
        """
        sufficient decrease constant
        """
    @wolfe_c1.setter
    def wolfe_c1(self, arg0: float) -> None:
        ...
    @property
    def wolfe_c2(self) -> float:
        """
        curvature constant
        """
    @wolfe_c2.setter
    def wolfe_c2(self, arg0: float) -> None:
        ...
class EarlyStoppingRule:
    """
    Held-out early stopping (learn/optim/early_stopping.h): stop after `patience` scores without a relative gain of `min_improvement`; the best point is returned
    """
    __hash__: typing.ClassVar[None] = None
    min_improvement: float
    patience: int
    def __copy__(self) -> EarlyStoppingRule:
        ...
    def __deepcopy__(self, memo: dict) -> EarlyStoppingRule:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
class Motion:
    """
    Skeleton + channel data of a BVH take (channels in degrees / file units)
    """
    frame_time: float
    @property
    def channels(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [F][C] channel values
        """
    @channels.setter
    def channels(self, arg0: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]) -> None:
        ...
    @property
    def duration(self) -> float:
        ...
    @property
    def end_site(self) -> list[bool]:
        ...
    @property
    def fps(self) -> float:
        ...
    @property
    def frames(self) -> int:
        ...
    @property
    def joint_channels(self) -> list[list[str]]:
        ...
    @property
    def joint_names(self) -> list[str]:
        """
        names of all joints, End Sites included (named <parent>_end)
        """
    @property
    def offsets(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [J][3] rest offsets from the parent
        """
    @property
    def parents(self) -> list[int]:
        ...
class PoseConfig:
    """
    Which joints a pose vector covers and the axes of the root's heading (motion/pose_vector.h)
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> PoseConfig:
        ...
    def __deepcopy__(self, memo: dict) -> PoseConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def forward_axis(self) -> int:
        """
        the axis the character faces (default +Z); differs from up_axis
        """
    @forward_axis.setter
    def forward_axis(self, arg0: int) -> None:
        ...
    @property
    def joints(self) -> list[str]:
        """
        joint names to cover; empty = every joint with rotation channels
        """
    @joints.setter
    def joints(self, arg0: list[str]) -> None:
        ...
    @property
    def up_axis(self) -> int:
        """
        0 = X, 1 = Y, 2 = Z (BVH convention: Y up)
        """
    @up_axis.setter
    def up_axis(self, arg0: int) -> None:
        ...
class ActivityConfig:
    """
    The activity scheme's levels (motion/annotation.h)
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> ActivityConfig:
        ...
    def __deepcopy__(self, memo: dict) -> ActivityConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def hysteresis(self) -> float:
        """
        fraction of a threshold
        """
    @hysteresis.setter
    def hysteresis(self, arg0: float) -> None:
        ...
    @property
    def min_run_s(self) -> float:
        """
        shorter runs are merged into a neighbour
        """
    @min_run_s.setter
    def min_run_s(self, arg0: float) -> None:
        ...
    @property
    def raised_is_active(self) -> bool:
        """
        a raised wrist is at least level 1
        """
    @raised_is_active.setter
    def raised_is_active(self, arg0: bool) -> None:
        ...
    @property
    def smoothing_s(self) -> float:
        """
        centred moving average of the speed
        """
    @smoothing_s.setter
    def smoothing_s(self, arg0: float) -> None:
        ...
    @property
    def speed_thresholds(self) -> list[float]:
        """
        ascending level boundaries in arm lengths per second
        """
    @speed_thresholds.setter
    def speed_thresholds(self, arg0: list[float]) -> None:
        ...
class AnnotationConfig:
    """
    How training frames are labelled (motion/annotation.h)
    """
    __hash__: typing.ClassVar[None] = None
    activity: ActivityConfig
    def __copy__(self) -> AnnotationConfig:
        ...
    def __deepcopy__(self, memo: dict) -> AnnotationConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    def check(self) -> None:
        """
        Raises ValueError on invalid settings.
        """
    @property
    def label_names(self) -> list[str]:
        """
        the K label names, index = label
        """
    @property
    def left_wrist(self) -> str:
        """
        joint name; empty: found by name
        """
    @left_wrist.setter
    def left_wrist(self, arg0: str) -> None:
        ...
    @property
    def right_wrist(self) -> str:
        """
        joint name; empty: found by name
        """
    @right_wrist.setter
    def right_wrist(self, arg0: str) -> None:
        ...
    @property
    def scheme(self) -> str:
        """
        one of annotation_schemes()
        """
    @scheme.setter
    def scheme(self, arg1: str) -> None:
        ...
    @property
    def threshold(self) -> float:
        """
        wrist lift (arm lengths) above which a wrist is raised
        """
    @threshold.setter
    def threshold(self, arg0: float) -> None:
        ...
    @property
    def up_axis(self) -> int:
        """
        0, 1 (BVH: Y) or 2
        """
    @up_axis.setter
    def up_axis(self, arg0: int) -> None:
        ...
class PitchConfig:
    """
    The f0 tracker (audio/pitch.h): YIN candidates + Viterbi
    """
    __hash__: typing.ClassVar[None] = None
    max_hz: float
    min_hz: float
    octave_cost: float
    octave_jump_cost: float
    silence_threshold: float
    voiced_unvoiced_cost: float
    voicing_threshold: float
    window_s: float
    def __copy__(self) -> PitchConfig:
        ...
    def __deepcopy__(self, memo: dict) -> PitchConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
class GlottalConfig:
    """
    Glottal inverse filtering for NAQ (audio/glottal.h)
    """
    __hash__: typing.ClassVar[None] = None
    gci_search: float
    leak: float
    min_half_window_s: float
    periods: float
    def __copy__(self) -> GlottalConfig:
        ...
    def __deepcopy__(self, memo: dict) -> GlottalConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def glottal_order(self) -> int:
        """
        0: round(rate / 4000)
        """
    @glottal_order.setter
    def glottal_order(self, arg0: int) -> None:
        ...
    @property
    def vocal_tract_order(self) -> int:
        """
        0: round(rate / 1000) - 4
        """
    @vocal_tract_order.setter
    def vocal_tract_order(self, arg0: int) -> None:
        ...
class TensenessCalibration:
    """
    A speaker's tenseness calibration (as a track's 'calibration' dict)
    """
    __hash__: typing.ClassVar[None] = None
    frames: int
    log_naq_median: float
    log_naq_scale: float
    peak_slope_median: float
    peak_slope_scale: float
    def __copy__(self) -> TensenessCalibration:
        ...
    def __deepcopy__(self, memo: dict) -> TensenessCalibration:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
class FeatureConfig:
    """
    Speech feature settings (audio/features.h, docs/features.md)
    """
    __hash__: typing.ClassVar[None] = None
    activity_headroom_db: float
    activity_range_db: float
    activity_snr_db: float
    calibration: TensenessCalibration
    energy_floor_db: float
    energy_window_s: float
    gap_fill_s: float
    glottal: GlottalConfig
    hangover_s: float
    min_calibration_frames: int
    min_log_naq_scale: float
    min_peak_slope_scale: float
    min_voiced_s: float
    pitch: PitchConfig
    slope_half_frames: int
    stationarity_bands: int
    tenseness_width: float
    def __copy__(self) -> FeatureConfig:
        ...
    def __deepcopy__(self, memo: dict) -> FeatureConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def analysis_rate(self) -> float:
        """
        Hz; everything is resampled to this
        """
    @analysis_rate.setter
    def analysis_rate(self, arg0: float) -> None:
        ...
    @property
    def cache_seconds(self) -> float:
        """
        decoded audio kept for the second pass
        """
    @cache_seconds.setter
    def cache_seconds(self, arg0: float) -> None:
        ...
    @property
    def fps(self) -> float:
        """
        motion frame rate of the output rows
        """
    @fps.setter
    def fps(self, arg0: float) -> None:
        ...
    @property
    def hop_s(self) -> float:
        """
        analysis frame step
        """
    @hop_s.setter
    def hop_s(self, arg0: float) -> None:
        ...
    @property
    def use_given_calibration(self) -> bool:
        """
        True: use `calibration` (e.g. a speaker's), False: fit per utterance
        """
    @use_given_calibration.setter
    def use_given_calibration(self, arg0: bool) -> None:
        ...
class AugmentConfig:
    """
    Degraded copies of every training take's speech (audio/augment.h, docs/features.md)
    """
    __hash__: typing.ClassVar[None] = None
    @staticmethod
    def standard() -> AugmentConfig:
        """
        the standard set (`coverbal train --augment standard`)
        """
    def __copy__(self) -> AugmentConfig:
        ...
    def __deepcopy__(self, memo: dict) -> AugmentConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def copies(self) -> list[str]:
        """
        the degradations, one name each
        """
    @property
    def seed(self) -> int:
        """
        copy c of take i uses a seed derived from (seed, i, c)
        """
    @seed.setter
    def seed(self, arg0: int) -> None:
        ...
    @property
    def spec(self) -> str:
        """
        'none', 'standard', or a comma list of white:SNR, pink:SNR, brown:SNR, room:RT60, band:LOW-HIGH, telephone, gain:DB, speed:FACTOR, mp3:KBPS, ogg:KBPS, opus:KBPS (read back as the explicit list)
        """
    @spec.setter
    def spec(self, arg1: str) -> None:
        ...
class ObservationConfig:
    """
    How the CRF expands its inputs (crf/observation.h)
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> ObservationConfig:
        ...
    def __deepcopy__(self, memo: dict) -> ObservationConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def bins(self) -> int:
        """
        quantile bins per raw feature (0 = none, else >= 2)
        """
    @bins.setter
    def bins(self, arg0: int) -> None:
        ...
    @property
    def context(self) -> int:
        """
        window of 2w+1 frames around the (lagged) centre
        """
    @context.setter
    def context(self, arg0: int) -> None:
        ...
    @property
    def deltas(self) -> bool:
        """
        standardised first differences
        """
    @deltas.setter
    def deltas(self, arg0: bool) -> None:
        ...
    @property
    def lag(self) -> int:
        """
        label t looks at features of frame t - lag
        """
    @lag.setter
    def lag(self, arg0: int) -> None:
        ...
    @property
    def values(self) -> bool:
        """
        standardised raw values
        """
    @values.setter
    def values(self, arg0: bool) -> None:
        ...
class CrfTrainConfig:
    """
    CRF training settings (crf/train.h, docs/crf.md)
    """
    __hash__: typing.ClassVar[None] = None
    lbfgs: LbfgsParams
    observation: ObservationConfig
    def __copy__(self) -> CrfTrainConfig:
        ...
    def __deepcopy__(self, memo: dict) -> CrfTrainConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def holdout_fraction(self) -> float:
        """
        last fraction of every sequence held out for early stopping (0 = none)
        """
    @holdout_fraction.setter
    def holdout_fraction(self, arg0: float) -> None:
        ...
    @property
    def l2(self) -> float:
        """
        L2 weight on theta (the loss is a per-frame mean)
        """
    @l2.setter
    def l2(self, arg0: float) -> None:
        ...
    @property
    def stopping(self) -> EarlyStoppingRule:
        """
        early stopping on the held-out part
        """
    @stopping.setter
    def stopping(self, arg0: EarlyStoppingRule) -> None:
        ...
    @property
    def transitions(self) -> bool:
        """
        False: per-frame logistic regression
        """
    @transitions.setter
    def transitions(self, arg0: bool) -> None:
        ...
class CrfModel:
    """
    A trained linear-chain CRF (speech features -> per-frame labels)
    """
    @staticmethod
    def from_bytes(data: bytes) -> CrfModel:
        """
        Inverse of to_bytes; raises InputError on damaged or unknown data.
        """
    @staticmethod
    def load(path: str) -> CrfModel:
        ...
    def predict(self, features: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.f_contiguous], gesture_amount: float = 0.0) -> dict:
        """
        features [T][D] float64 -> dict(labels [T] Viterbi path, marginals [T][K] p(y_t = k | x),
        log_partition, path_log_probability, gesture_bias). gesture_amount shifts the decision (crf/model.h;
        0: none; gesture_bias is the bias it chose).
        """
    def save(self, path: str) -> None:
        ...
    def to_bytes(self) -> bytes:
        """
        The versioned CRF byte format (docs/crf.md).
        """
    @property
    def config(self) -> ObservationConfig:
        """
        ObservationConfig the model was trained with
        """
    @property
    def end(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        ...
    @property
    def input_dimension(self) -> int:
        """
        D: columns predict() expects
        """
    @property
    def label_names(self) -> list[str]:
        ...
    @property
    def num_labels(self) -> int:
        ...
    @property
    def start(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        ...
    @property
    def state_weights(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [F][K]; row 0 is the per-label bias
        """
    @property
    def transition(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [K][K] prev -> next
        """
class GpdmValidation:
    """
    GPDM held-out early stopping (learn/gp/gpdm_train.h): checked every `interval` iterations by projecting the held-out poses
    """
    __hash__: typing.ClassVar[None] = None
    interval: int
    projection_iterations: int
    rule: EarlyStoppingRule
    def __copy__(self) -> GpdmValidation:
        ...
    def __deepcopy__(self, memo: dict) -> GpdmValidation:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
class GpdmConfig:
    """
    GPDM training settings (learn/gp/gpdm_train.h, docs/gpdm.md)
    """
    __hash__: typing.ClassVar[None] = None
    lbfgs: LbfgsParams
    validation: GpdmValidation
    def __copy__(self) -> GpdmConfig:
        ...
    def __deepcopy__(self, memo: dict) -> GpdmConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    def resolved_inducing_points(self, frames: int) -> int:
        """
        Inducing points for N training frames (the size rule when inducing_points is -1; 0 = dense).
        """
    @property
    def balanced(self) -> bool:
        """
        balanced GPDM: lambda = D/Q
        """
    @balanced.setter
    def balanced(self, arg0: bool) -> None:
        ...
    @property
    def blas_threads(self) -> int:
        """
        OpenBLAS threads (0 = library default)
        """
    @blas_threads.setter
    def blas_threads(self, arg0: int) -> None:
        ...
    @property
    def dynamics_weight(self) -> float:
        """
        lambda; 0 = GPLVM
        """
    @dynamics_weight.setter
    def dynamics_weight(self, arg0: float) -> None:
        ...
    @property
    def fix_dynamics_kernel(self) -> bool:
        """
        dense: dynamics kernel kept at its start
        """
    @fix_dynamics_kernel.setter
    def fix_dynamics_kernel(self, arg0: bool) -> None:
        ...
    @property
    def fix_latent_scale(self) -> bool:
        """
        dense: mapping RBF width fixed at 1
        """
    @fix_latent_scale.setter
    def fix_latent_scale(self, arg0: bool) -> None:
        ...
    @property
    def inducing_points(self) -> int:
        """
        0 = dense; M > 0 = sparse (DTC); -1 = by size (dense up to 2500 frames, else 300)
        """
    @inducing_points.setter
    def inducing_points(self, arg0: int) -> None:
        ...
    @property
    def latent_dim(self) -> int:
        """
        Q (the paper's 9)
        """
    @latent_dim.setter
    def latent_dim(self, arg0: int) -> None:
        ...
    @property
    def learn_scales(self) -> bool:
        """
        learn W
        """
    @learn_scales.setter
    def learn_scales(self, arg0: bool) -> None:
        ...
    @property
    def mapping_bias(self) -> bool:
        """
        bias term in the mapping kernel
        """
    @mapping_bias.setter
    def mapping_bias(self, arg0: bool) -> None:
        ...
    @property
    def mapping_snr(self) -> float:
        """
        dense: > 0 fixes the mapping's signal-to-noise ratio
        """
    @mapping_snr.setter
    def mapping_snr(self, arg0: float) -> None:
        ...
    @property
    def min_dimension_sd(self) -> float:
        """
        dimensions below this sd are not modelled
        """
    @min_dimension_sd.setter
    def min_dimension_sd(self, arg0: float) -> None:
        ...
    @property
    def profile_scales(self) -> bool:
        """
        dense: W in closed form
        """
    @profile_scales.setter
    def profile_scales(self, arg0: bool) -> None:
        ...
    @property
    def warm_start_iterations(self) -> int:
        """
        warm start cap (0 = lbfgs's)
        """
    @warm_start_iterations.setter
    def warm_start_iterations(self, arg0: int) -> None:
        ...
    @property
    def warm_start_stride(self) -> int:
        """
        dense: > 1 warm-starts on every k-th frame
        """
    @warm_start_stride.setter
    def warm_start_stride(self, arg0: int) -> None:
        ...
class PredictorConfig:
    """
    Latent predictor training (learn/gp/latent_predictor.h)
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> PredictorConfig:
        ...
    def __deepcopy__(self, memo: dict) -> PredictorConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def max_iterations(self) -> int:
        """
        L-BFGS on the hyperparameters
        """
    @max_iterations.setter
    def max_iterations(self, arg0: int) -> None:
        ...
    @property
    def max_training_pairs(self) -> int:
        """
        evenly subsampled above this
        """
    @max_training_pairs.setter
    def max_training_pairs(self, arg0: int) -> None:
        ...
class GpKernel:
    """
    GP covariance: rbf + linear + bias + white noise (hyperparameter values)
    """
    @property
    def bias(self) -> float:
        ...
    @property
    def has_bias(self) -> bool:
        ...
    @property
    def has_linear(self) -> bool:
        ...
    @property
    def linear_variance(self) -> float:
        ...
    @property
    def noise_precision(self) -> float:
        ...
    @property
    def rbf_inverse_width(self) -> float:
        ...
    @property
    def rbf_variance(self) -> float:
        ...
class GpdmModel:
    """
    A trained GPDM: latent points, latent->pose GP mapping, dynamics
    """
    @staticmethod
    def from_arrays(arrays: dict) -> GpdmModel:
        """
        Rebuilds a model from arrays().
        """
    def arrays(self) -> dict:
        """
        Named arrays (dict str -> 2-D float array) holding the whole model.
        """
    def predict_mean(self, latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        GP mean poses [M][D] for latent points [M][Q].
        """
    def predict_variance(self, latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        Predictive variance [M][D] per pose dimension for latent points [M][Q].
        """
    def project(self, pose: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)], max_iterations: int = 100, use_variance: bool = False) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        """
        Latent point [Q] of a pose [D], optimised from the nearest training reconstruction (least squares;
        use_variance: full -log p(y|x)). max_iterations 0 returns the nearest-neighbour start.
        """
    def project_all(self, poses: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], max_iterations: int = 100, use_variance: bool = False, threads: int = 1) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        Projects every row of poses [M][D] -> [M][Q] (rows split over `threads` threads).
        """
    def reconstruction_rms(self, poses: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], max_iterations: int = 100, threads: int = 1) -> float:
        """
        RMS of poses [M][D] minus their reconstruction (projected, then the GP mean): the held-out error.
        """
    @property
    def X(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [N][Q] latent points
        """
    @property
    def active_dims(self) -> list[int]:
        """
        pose dimensions the GP models
        """
    @property
    def dynamics(self) -> GpKernel:
        ...
    @property
    def fitted(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [N][D] reconstructions mean(X) of the training frames
        """
    @property
    def inducing(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        ...
    @property
    def latent_dim(self) -> int:
        ...
    @property
    def mapping(self) -> GpKernel:
        ...
    @property
    def mean(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        ...
    @property
    def pose_dim(self) -> int:
        ...
    @property
    def scales(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        ...
    @property
    def sequence_lengths(self) -> list[int]:
        ...
class LatentPredictor:
    """
    Second-order latent GP predictor: forward f(x_{t-2}, x_{t-1}) -> x_t or backward g(x_{t+2}, x_{t+1}) -> x_t
    """
    @staticmethod
    def from_arrays(arrays: dict, prefix: str) -> LatentPredictor:
        ...
    def __call__(self, a: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)], b: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        """
        predict(a, b): usable wherever synthesize() takes a predictor callable
        """
    def arrays(self, prefix: str) -> dict:
        ...
    def predict(self, a: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)], b: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)]:
        ...
    @property
    def backward(self) -> bool:
        ...
    @property
    def latent_dim(self) -> int:
        ...
class BeatWarpConfig:
    """
    Beat-level re-timing of synthesized pieces (synth/beat_warp.h)
    """
    __hash__: typing.ClassVar[None] = None
    drive_sd_floor: float
    speed_sd_floor: float
    def __copy__(self) -> BeatWarpConfig:
        ...
    def __deepcopy__(self, memo: dict) -> BeatWarpConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def lag_frames(self) -> int:
        """
        motion follows speech by
        """
    @lag_frames.setter
    def lag_frames(self, arg0: int) -> None:
        ...
    @property
    def max_offset_frames(self) -> float:
        """
        offset bound
        """
    @max_offset_frames.setter
    def max_offset_frames(self, arg0: float) -> None:
        ...
    @property
    def max_rate_change(self) -> float:
        """
        rate bound r
        """
    @max_rate_change.setter
    def max_rate_change(self, arg0: float) -> None:
        ...
    @property
    def rate_penalty(self) -> float:
        """
        cost of a rate change
        """
    @rate_penalty.setter
    def rate_penalty(self, arg0: float) -> None:
        ...
    @property
    def resolution(self) -> int:
        """
        grid points per frame
        """
    @resolution.setter
    def resolution(self, arg0: int) -> None:
        ...
class SynthesisConfig:
    """
    Parameters of synthesize(); see docs/synthesis.md
    """
    __hash__: typing.ClassVar[None] = None
    def __copy__(self) -> SynthesisConfig:
        ...
    def __deepcopy__(self, memo: dict) -> SynthesisConfig:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def beat(self) -> BeatWarpConfig:
        """
        beat timing settings
        """
    @beat.setter
    def beat(self, arg0: BeatWarpConfig) -> None:
        ...
    @property
    def beat_timing(self) -> bool:
        """
        re-time pieces to the speech (synth/beat_warp.h)
        """
    @beat_timing.setter
    def beat_timing(self, arg0: bool) -> None:
        ...
    @property
    def distance_weight(self) -> float:
        """
        selection: latent start-to-end distance
        """
    @distance_weight.setter
    def distance_weight(self, arg0: float) -> None:
        ...
    @property
    def length_weight(self) -> float:
        """
        selection: |ln(segment length / run length)|
        """
    @length_weight.setter
    def length_weight(self, arg0: float) -> None:
        ...
    @property
    def max_time_warp(self) -> float:
        """
        fraction a segment may be stretched/squeezed
        """
    @max_time_warp.setter
    def max_time_warp(self, arg0: float) -> None:
        ...
    @property
    def min_chain_frames(self) -> int:
        """
        shortest chained remainder
        """
    @min_chain_frames.setter
    def min_chain_frames(self, arg0: int) -> None:
        ...
    @property
    def repeat_penalty(self) -> float:
        """
        selection: cost of a recently used segment
        """
    @repeat_penalty.setter
    def repeat_penalty(self, arg0: float) -> None:
        ...
    @property
    def repeat_window(self) -> int:
        """
        how many previous choices count as recent
        """
    @repeat_window.setter
    def repeat_window(self, arg0: int) -> None:
        ...
    @property
    def seed(self) -> int:
        """
        variations: same seed, same output
        """
    @seed.setter
    def seed(self, arg0: int) -> None:
        ...
    @property
    def transition_length_step(self) -> int:
        """
        M increment per retry
        """
    @transition_length_step.setter
    def transition_length_step(self, arg0: int) -> None:
        ...
    @property
    def transition_max_length(self) -> int:
        """
        last M tried
        """
    @transition_max_length.setter
    def transition_max_length(self, arg0: int) -> None:
        ...
    @property
    def transition_start_length(self) -> int:
        """
        first M tried (>= 5)
        """
    @transition_start_length.setter
    def transition_start_length(self, arg0: int) -> None:
        ...
    @property
    def transition_threshold(self) -> float:
        """
        accept MSD <= this; <= 0 derives it from the training latent steps
        """
    @transition_threshold.setter
    def transition_threshold(self, arg0: float) -> None:
        ...
    @property
    def transition_threshold_quantile(self) -> float:
        """
        derived threshold = this quantile of training squared latent steps
        """
    @transition_threshold_quantile.setter
    def transition_threshold_quantile(self, arg0: float) -> None:
        ...
    @property
    def variation(self) -> float:
        """
        selection: weight of the seeded U[0,1) noise
        """
    @variation.setter
    def variation(self, arg0: float) -> None:
        ...
class GenerateOptions:
    """
    Generation settings (model/generation.h)
    """
    __hash__: typing.ClassVar[None] = None
    synthesis: SynthesisConfig
    def __copy__(self) -> GenerateOptions:
        ...
    def __deepcopy__(self, memo: dict) -> GenerateOptions:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def decoding(self) -> str:
        """
        how poses come from the synthesized path: capture, gp-mean (the first is the default; synth/pose_decoding.h)
        """
    @decoding.setter
    def decoding(self, arg1: str) -> None:
        ...
    @property
    def fps(self) -> float:
        """
        output frame rate (any, e.g. 29.97)
        """
    @fps.setter
    def fps(self, arg0: float) -> None:
        ...
    @property
    def gesture_amount(self) -> float:
        """
        shift of the speech model's decision, GESTURE_AMOUNT_MIN..MAX (0: the model's own): a
        bias on the gesture labels that moves the expected gesture share from the model's own e0
        to e0 + a (1 - e0) (a > 0) or e0 (1 + a) (a < 0); crf/model.h
        """
    @gesture_amount.setter
    def gesture_amount(self, arg0: float) -> None:
        ...
class TrainOptions:
    """
    Model training settings (model/training.h)
    """
    __hash__: typing.ClassVar[None] = None
    crf: CrfTrainConfig
    gpdm: GpdmConfig
    predictors: PredictorConfig
    def __copy__(self) -> TrainOptions:
        ...
    def __deepcopy__(self, memo: dict) -> TrainOptions:
        ...
    def __eq__(self, arg0: typing.Any) -> bool:
        ...
    def __init__(self, **kwargs) -> None:
        """
        Defaults, with any field given by keyword.
        """
    def __repr__(self) -> str:
        ...
    @property
    def annotation(self) -> AnnotationConfig:
        """
        how training frames are labelled
        """
    @annotation.setter
    def annotation(self, arg0: AnnotationConfig) -> None:
        ...
    @property
    def augment(self) -> AugmentConfig:
        """
        degraded copies of every take's speech the CRF also learns from (AugmentConfig)
        """
    @augment.setter
    def augment(self, arg0: AugmentConfig) -> None:
        ...
    @property
    def crf_input(self) -> str:
        """
        what the CRF reads per frame: relative+speaking, values+speaking, values, normalized+speaking, normalized (the first is the default)
        """
    @crf_input.setter
    def crf_input(self, arg1: str) -> None:
        ...
    @property
    def features(self) -> FeatureConfig:
        """
        speech features (fps is the model's)
        """
    @features.setter
    def features(self, arg0: FeatureConfig) -> None:
        ...
    @property
    def fps(self) -> float:
        """
        model frame rate (the paper's 15)
        """
    @fps.setter
    def fps(self, arg0: float) -> None:
        ...
    @property
    def gpdm_validation_poses(self) -> int:
        """
        > 0: GPDM early stopping on up to this many held-out poses between training frames
        """
    @gpdm_validation_poses.setter
    def gpdm_validation_poses(self, arg0: int) -> None:
        ...
    @property
    def pose(self) -> PoseConfig:
        """
        the pose vector's joints and axes (PoseConfig), stored in the model
        """
    @pose.setter
    def pose(self, arg0: PoseConfig) -> None:
        ...
class Model:
    """
    A trained Coverbal model (speech->annotation CRF + annotation->motion GPDM). Load with load_model().
    """
    def save(self, path: str) -> None:
        """
        Writes the model file atomically.
        """
    @property
    def annotation(self) -> AnnotationConfig:
        """
        the AnnotationConfig of the training labels
        """
    @property
    def annotation_scheme(self) -> str:
        """
        how the training frames were labelled (one of annotation_schemes())
        """
    @property
    def backward(self) -> LatentPredictor:
        """
        latent predictor g
        """
    @property
    def crf(self) -> CrfModel:
        """
        the speech model (only meaningful when has_speech_model)
        """
    @property
    def crf_input(self) -> str:
        ...
    @property
    def features(self) -> FeatureConfig:
        """
        FeatureConfig its speech features were measured with (generation uses it; fps is the model's)
        """
    @property
    def forward(self) -> LatentPredictor:
        """
        latent predictor f
        """
    @property
    def fps(self) -> float:
        """
        model frame rate (labels, latent path)
        """
    @property
    def frame_labels(self) -> list[int]:
        """
        [N] training label of every latent point
        """
    @property
    def frame_sequence(self) -> list[int]:
        """
        [N] training take of every latent point
        """
    @property
    def gpdm(self) -> GpdmModel:
        """
        the motion model
        """
    @property
    def has_speech_model(self) -> bool:
        ...
    @property
    def label_names(self) -> list[str]:
        ...
    @property
    def latent(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [N][Q] training latent points
        """
    @property
    def pose(self) -> PoseConfig:
        """
        the PoseConfig it was trained with: the joints covered and the axes
        """
    @property
    def pose_joints(self) -> list[str]:
        ...
    @property
    def provenance_json(self) -> str:
        ...
    @property
    def segments(self) -> typing.Annotated[numpy.ndarray, numpy.int32, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [S][4] int rows (label, sequence, start row of latent, length)
        """
    @property
    def skeleton(self) -> Motion:
        """
        the training skeleton with its base pose, as a one-frame Motion
        """
    @property
    def training_poses(self) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
        """
        [N][D] pose vectors of the training frames ([0][D] in models written before they were stored)
        """
class StreamSession:
    """
    Live gestures (stream/session.h): speech samples pushed as they are spoken, poses out at fps as
    soon as they are final (never revised). preset: one of STREAM_PRESETS; seed, decoding and
    gesture_amount as generate's (the amount as a running bias over the speech so far; beat
    timing is not streamed). The motion runs on across flush().
    """
    def __init__(self, model: Model, preset: str = 'default', fps: float = 30.0, seed: int = 0, decoding: str = 'capture', gesture_amount: float = 0.0) -> None:
        ...
    def flush(self) -> dict:
        """
        Ends the utterance: the rest of its poses. Returns dict(poses: [n][D] the model's pose vectors (model.pose_joints, as generate's), frames: [n] output
        frame indices j (time j / fps on the session clock), labels: [n] the label each pose left with, decided_s:
        [n] seconds of audio pushed over the session when the pose became final).
        """
    def push(self, samples: typing.Any, sample_rate: float) -> dict:
        """
        Samples [n] (mono) or [n][channels] at sample_rate Hz (one rate per utterance); the poses
        that became final. Returns dict(poses: [n][D] the model's pose vectors (model.pose_joints, as generate's), frames: [n] output
        frame indices j (time j / fps on the session clock), labels: [n] the label each pose left with, decided_s:
        [n] seconds of audio pushed over the session when the pose became final).
        """
    @property
    def counts(self) -> dict:
        """
        model frames emitted, pieces played, transitions, fallbacks, planned chains a label change replaced
        """
    @property
    def decoding(self) -> str:
        ...
    @property
    def dimension(self) -> int:
        ...
    @property
    def fps(self) -> float:
        ...
    @property
    def label_latency_s(self) -> float:
        """
        from a sample to the label that depends on it, seconds
        """
    @property
    def latency_s(self) -> float:
        """
        how far the output lags the input, seconds: the most a pose leaves after its time
        """
    @property
    def send_delay_s(self) -> float:
        """
        when a paced sender sends a pose after its time, and what a player delays the sound by: latency_s and a margin for compute (SEND_MARGIN_S)
        """
    @property
    def warnings(self) -> list[str]:
        ...
class SoundInput:
    """
    A sound device opened for reading (a microphone): 16-bit samples as floats in [-1, 1).
    """
    def __enter__(self) -> typing.Any:
        ...
    def __exit__(self, *args) -> None:
        ...
    def __init__(self, name: str = '', rate: float = 16000.0, channels: int = 1) -> None:
        """
        name: '' for the default input device, else a device of input_devices() whose name equals it (or
        contains it). InputError naming the device and listing those there are if there is no such device or
        it cannot be opened at rate Hz with channels channels.
        """
    def close(self) -> None:
        """
        Stops reading and lets the device go; a read after it raises ValueError.
        """
    def read(self, frames: int) -> typing.Annotated[numpy.ndarray, numpy.float32]:
        """
        Blocks (without the GIL) until frames sample frames arrived: [frames][channels] float32.
        """
    @property
    def channels(self) -> int:
        ...
    @property
    def name(self) -> str:
        """
        The device's full name.
        """
    @property
    def overflows(self) -> int:
        """
        Reads so far in which the device dropped samples that were not read in time.
        """
    @property
    def rate(self) -> float:
        ...
    @property
    def silence_warning(self) -> str:
        """
        '' until the device gave only exact zeros for SILENT_INPUT_S (muted, disconnected, or
        not allowed to this program), then what that means and what to do; '' for good once a
        sample was not zero.
        """
def active_speech_power(samples: typing.Any, sample_rate: float) -> float:
    """
    Mean power of the 20-ms frames within 40 dB of the loudest (the level noise SNRs are set against).
    """
def annotate(motion: Motion, config: AnnotationConfig | None = None, **kwargs) -> dict:
    """
    Annotation of every frame: dict(labels, lift [F][2], wrist_speed [F] (arm lengths/s), segments, wrists).
    config: AnnotationConfig (default: the paper's wrist-height labels); keywords override its fields, e.g.
    annotate(motion, scheme='activity') or annotate(motion, threshold=0.3).
    """
def annotate_bvh(path: str, fps: float = 15.0, config: AnnotationConfig | None = None, **kwargs) -> dict:
    """
    Reads a BVH file, resamples to fps (default: the model rate) and annotates it (see annotate).
    """
def annotation_schemes() -> list:
    """
    The annotation schemes [(name, title, description)], the default first (the CLI's and the add-on's list).
    """
def audio_file_info(path: str) -> dict:
    """
    What an audio file holds, read from its header without decoding it: {sample_rate, channels, frames,
    format, warnings} (warnings: e.g. data shorter than the header says, with how much is there). Raises
    InputError naming the file for a missing, unreadable or non-audio file, or one libsndfile cannot open.
    """
def build_segment_table(frame_labels: list[int], frame_sequence: list[int]) -> typing.Annotated[numpy.ndarray, numpy.int32, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
    """
    Segments [S][4] (label, sequence, start, length): the runs of equal labels inside each sequence.
    """
def compute_features(path: str, fps: float | None = None, progress: typing.Any = None, config: FeatureConfig | None = None, **kwargs) -> dict:
    """
    Speech features of an audio file (any format libsndfile reads), one row per motion frame.
    Row k stands for time k/fps; T = ceil(duration * fps). Returns a dict: values [T][9] (columns `names`, the
    paper's order, 0 where not speaking), normalized [T][9], speaking [T], voiced [T], f0 [T] (tracker, 0
    unvoiced), loudness_db [T] (ungated), stats {mean, std, count}, calibration (tenseness), source, fps,
    duration_s. config: FeatureConfig; keywords override its fields (fps also positionally).
    progress(fraction, stage) may return False to cancel (raises Cancelled). See docs/features.md.
    """
def compute_features_samples(samples: typing.Any, sample_rate: float, fps: float | None = None, progress: typing.Any = None, config: FeatureConfig | None = None, **kwargs) -> dict:
    """
    As compute_features, for samples in memory: [n] (mono) or [n][channels] (rows are sample
    frames, mixed down), any real dtype, at sample_rate Hz (resampled to 16 kHz), every sample
    finite and within +-MAX_SAMPLE_MAGNITUDE (InputError naming the sample otherwise). For
    formats decoded elsewhere, e.g. Blender's aud.
    Row k stands for time k/fps; T = ceil(duration * fps). Returns a dict: values [T][9] (columns `names`, the
    paper's order, 0 where not speaking), normalized [T][9], speaking [T], voiced [T], f0 [T] (tracker, 0
    unvoiced), loudness_db [T] (ungated), stats {mean, std, count}, calibration (tenseness), source, fps,
    duration_s. config: FeatureConfig; keywords override its fields (fps also positionally).
    progress(fraction, stage) may return False to cancel (raises Cancelled). See docs/features.md.
    """
def crf_train(features: list, labels: list, label_names: list[str] = ['non-gesture', 'gesture'], config: CrfTrainConfig | None = None, progress: typing.Any = None, log: typing.Any = None, **kwargs) -> tuple:
    """
    Trains a linear-chain CRF. features: list of [T_n][D] arrays, labels: list of [T_n] int arrays in
    [0, len(label_names)). config: CrfTrainConfig; keywords override its fields (observation=, l2=, lbfgs=,
    holdout_fraction=, stopping=, transitions=). log(iteration, loss, gradient_norm, heldout_loss, seconds)
    is called per iteration. Returns (CrfModel, info dict with log, stop_reason, best_iteration, converged,
    seconds, training_frames, heldout_frames). progress may return False to cancel (raises Cancelled).
    """
def decode_synthesis(model: Model, latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], source: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 1)], fps: float, frames: int, decoding: str | None = None) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
    """
    A synthesized path (synthesize()'s latent [T][Q] and source [T] at the model rate) -> pose vectors
    [frames][D] at fps, as generate decodes it (decoding: one of DECODINGS, default the first; 'capture'
    needs a model with training_poses). synth/pose_decoding.h.
    """
def degrade_samples(samples: typing.Any, sample_rate: float, degradation: str, seed: int = 0) -> typing.Annotated[numpy.ndarray, numpy.float32]:
    """
    A degraded copy (float32) of mono samples [n], as training augmentation makes it: degradation is one name
    of AugmentConfig.spec ('pink:15', 'room:0.5', 'telephone', 'speed:1.1', ...). Noise SNRs are measured on
    active speech; speed copies are round(n / factor) long, the others n.
    """
def format_bvh(motion: Motion, precision: int = 6) -> str:
    ...
def generate(model: Model, path: str, fps: float | None = None, seed: int | None = None, progress: typing.Any = None, beat_timing: bool | None = None, options: GenerateOptions | None = None, gesture_amount: float | None = None) -> dict:
    """
    Speech file -> gestures. Returns dict(motion: Motion at fps on the training skeleton, labels [T] and marginals [T][K] at the model
    rate, latent [T][Q], speaking [T], duration_s, warnings: list of str, e.g. a truncated file read as far as it goes,
    decoding: the one used). options: GenerateOptions; fps, seed and beat_timing
    override its fields where given (beat_timing: re-time segments to the speech's loudness); so does gesture_amount
    where the speech model labels the frames (GESTURE_AMOUNT_MIN..MAX, 0: the model's own decision).
    """
def generate_from_labels(model: Model, labels: list[int], duration_s: float = 0.0, fps: float | None = None, seed: int | None = None, progress: typing.Any = None, beat_timing: bool | None = None, audio_samples: typing.Any = None, sample_rate: float = 0.0, options: GenerateOptions | None = None) -> dict:
    """
    Label track at the model rate (e.g. edited by an artist) -> gestures, skipping the speech model.
    beat_timing needs the speech: audio_samples [n] or [n][channels] at sample_rate. Returns dict(motion: Motion at fps on the training skeleton, labels [T] and marginals [T][K] at the model
    rate, latent [T][Q], speaking [T], duration_s, warnings: list of str, e.g. a truncated file read as far as it goes,
    decoding: the one used). options: GenerateOptions; fps, seed and beat_timing
    override its fields where given (beat_timing: re-time segments to the speech's loudness); so does gesture_amount
    where the speech model labels the frames (GESTURE_AMOUNT_MIN..MAX, 0: the model's own decision).
    """
def generate_samples(model: Model, samples: typing.Any, sample_rate: float, fps: float | None = None, seed: int | None = None, progress: typing.Any = None, beat_timing: bool | None = None, options: GenerateOptions | None = None, gesture_amount: float | None = None) -> dict:
    """
    As generate, for samples in memory (e.g. decoded by Blender's aud): [n] (mono) or [n][channels]
    (rows are sample frames), any real dtype, at sample_rate Hz. Returns dict(motion: Motion at fps on the training skeleton, labels [T] and marginals [T][K] at the model
    rate, latent [T][Q], speaking [T], duration_s, warnings: list of str, e.g. a truncated file read as far as it goes,
    decoding: the one used). options: GenerateOptions; fps, seed and beat_timing
    override its fields where given (beat_timing: re-time segments to the speech's loudness); so does gesture_amount
    where the speech model labels the frames (GESTURE_AMOUNT_MIN..MAX, 0: the model's own decision).
    """
def input_devices() -> list:
    """
    The sound devices with input channels: [dict(name, host_api, max_channels, default_rate)]. RuntimeError
    where PortAudio cannot be loaded (saying what to install) or started; ValueError in a build without it
    (SOUND_INPUT_BUILT False).
    """
def join_generated_runs(mean: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], known_poses: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], known: list[bool], fps: float) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
    """
    capture decoding's join step (synth/pose_decoding.h): known_poses [T][D] where known [T] is true, elsewhere
    mean [T][D] plus the correction that continues the known frames' position and velocity on both sides,
    blended with the cubic Hermite of the known poses by the span between them at the rows' rate fps (a model's
    fps as its capture decoding does; 0: no blend, the GP's shape throughout).
    """
def latent_path_statistics(X: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], sequence_lengths: list[int]) -> dict:
    """
    Step lengths |x_t - x_{t-1}| inside sequences: dict(mean, median, p95, max, mean_acceleration_ratio).
    """
def latent_step_statistics(latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], segments: typing.Annotated[numpy.ndarray, numpy.int32, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], quantile: float = 0.8) -> dict:
    """
    Squared latent steps inside segments: dict(count, mean_square_step, quantile_square_step, latent_variance).
    """
def load_model(path: str) -> Model:
    """
    Loads a model file; raises InputError naming the file on damage or a wrong version.
    """
def local_rotations(motion: Motion) -> typing.Annotated[numpy.ndarray, numpy.float64]:
    """
    [F][J][4] local joint rotations as quaternions (w, x, y, z).
    """
def motion_from_pose_vectors(base: Motion, Y: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], joints: list[str], fps: float) -> Motion:
    """
    Inverse of pose_vectors: Y [F][3*J] -> Motion on base's skeleton at fps; uncovered joints and the root
    translation come from base's first frame (e.g. Model.skeleton).
    """
def motion_from_poses(model: Model, poses: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], fps: float) -> Motion:
    """
    Pose vectors [M][D] in the model's layout (a StreamSession's poses, decode_synthesis') -> Motion on the
    training skeleton at fps (uncovered joints and the root translation from the model's base frame).
    """
def parse_bvh(text: str, source_name: str = '<bvh>') -> Motion:
    """
    Parses BVH text; errors name source_name and the line.
    """
def pose_vectors(motion: Motion, joints: list[str] = []) -> tuple:
    """
    Pose vectors [F][3*J] (exp maps, root heading and translation removed) and the covered joint names.
    """
def principal_axes(X: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], k: int) -> tuple:
    """
    PCA of the rows of X [N][D]: (mean [D], axes [D][k] largest variance first, variances [k]).
    """
def read_audio(path: str, sample_rate: float = 16000.0) -> tuple:
    """
    (samples float32 [N] mono, sample_rate): the whole file decoded by libsndfile (WAV, AIFF, FLAC, Ogg, MP3,
    ...), channels averaged, resampled to sample_rate. For Blenders without audaspace's Python module. Raises
    InputError naming the file for a missing, unreadable, empty or non-audio file, or a non-finite sample.
    """
def read_bvh(path: str) -> Motion:
    """
    Reads a BVH file; raises InputError naming the file and line on malformed input.
    """
def resample(motion: Motion, fps: float) -> Motion:
    """
    Resamples to another frame rate (slerp rotations, lerp translations); keeps start and duration.
    """
def resample_latent(latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], fps_in: float, fps_out: float, frame_count: int = -1) -> typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')]:
    """
    Catmull-Rom resampling of a latent path [T][Q] from fps_in to fps_out; frame_count < 0 means
    round(T * fps_out / fps_in). Output frame j is at time j / fps_out.
    """
def reverberation_time(impulse_response: typing.Any, sample_rate: float) -> float:
    """
    RT60 in s of an impulse response (Schroeder decay, T20 extrapolated to 60 dB).
    """
def room_impulse_response(sample_rate: float, rt60: float, seed: int = 0) -> typing.Annotated[numpy.ndarray, numpy.float32]:
    """
    The synthetic room impulse response augmentation convolves with (float32, 1.5 RT60 long).
    """
def speech_labels(model: Model, path: str, lag: int | None = None, progress: typing.Any = None) -> list[int]:
    """
    Speech file -> the model CRF's label per frame at the model's rate: the whole recording's Viterbi path,
    or with lag, the model's own chain decoded with a fixed lag, each label final lag frames after it
    (crf/fixed_lag.h; the features are still computed from the whole file, and a live stream's decoder also
    takes its preset's switch penalty: stream_speech_labels).
    """
def stream_speech_labels(model: Model, path: str, preset: str = 'default', pitch_lag: int | None = None, activity_lag: int | None = None, gap_hold_s: float | None = None, crf_lag: int | None = None, observation_ahead: int | None = None, switch_penalty: float | None = None, progress: typing.Any = None) -> dict:
    """
    Speech file -> the labels a live stream gives it, with a preset of STREAM_PRESETS ('default': 0.36 s
    behind the speech with the demo model, 'low': 0.20 s) and any of its settings overridden: the audio
    pushed 10 ms at a time through causal
    features (pitch_lag and activity_lag in 10 ms analysis frames, gap_hold_s of a pause held as speech),
    causal CRF inputs and the CRF decoded with a fixed lag (crf_lag frames at the model's rate), each frame
    scored once observation_ahead rows past it arrived (-1: all its observation window reaches), switch_penalty
    nats taken from every change of label in the decoder. Returns
    {'labels': [T], 'speaking': [T] (0/1), 'latency_s': from a sample to the label that depends on it,
    'decided_at': [T] samples at the model's analysis rate (model.features.analysis_rate) that had arrived
    when each label was decided}.
    """
def synth_transition(ends: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], length: int, forward: typing.Any, backward: typing.Any) -> dict:
    """
    One transition of length M >= 4 between known points ends [4][Q]; dict(path [M][Q], forward, backward,
    mean_square_step, mean_square_disagreement).
    """
def synthesize(labels: list[int], latent: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], segments: typing.Annotated[numpy.ndarray, numpy.int32, pybind11_stubgen.typing_ext.DynamicSize('m', 'n'), numpy.ndarray.flags.c_contiguous], forward: typing.Any, backward: typing.Any, config: SynthesisConfig | None = None, progress: typing.Any = None, **kwargs) -> dict:
    """
    Latent path [T][Q] for a label track [T] (model frame rate), from training segments joined by the paper's
    GP interpolation (Chiu & Marsella 2014, 3.3). latent: training latent X [N][Q]; segments: int [S][4] rows
    (label, sequence, start row in X, length); forward / backward: a model's LatentPredictor, or callables
    forward(a=x[t-2], b=x[t-1]) and backward(a=x[t+2], b=x[t+1]) returning x[t] [Q]. config: SynthesisConfig;
    keywords override its fields. Returns dict(latent, chosen_segments (-1: dropped by the fallback), pieces,
    transitions, transition_threshold). Decode after resample_latent. See docs/synthesis.md.
    """
def train_gpdm(Y: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], sequence_lengths: list[int], config: GpdmConfig | None = None, validation_poses: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')] | None = None, on_iteration: typing.Any = None, progress: typing.Any = None, **kwargs) -> tuple:
    """
    Trains a GPDM on poses Y [N][D] made of consecutive sequences (lengths sum to N). config: GpdmConfig;
    keywords override its fields (latent_dim=, inducing_points=, lbfgs=LbfgsParams(...), validation=...).
    validation_poses [M][D] (frames not in Y) turn on held-out early stopping (GpdmValidation).
    on_iteration(dict) -> False stops early (with validation: the best check is returned);
    progress(fraction, stage) -> False cancels (the lowest-objective point so far is returned).
    Returns (GpdmModel, report dict with iterations, seconds, stop_reason, log, validation,
    best_validation_iteration, early_stopped, ...).
    """
def train_latent_predictor(X: typing.Annotated[numpy.ndarray, numpy.float64, pybind11_stubgen.typing_ext.DynamicSize('m', 'n')], sequence_lengths: list[int], backward: bool = False, config: PredictorConfig | None = None, progress: typing.Any = None, **kwargs) -> LatentPredictor:
    """
    Trains the forward (or backward) second-order latent predictor on latent paths X [N][Q].
    config: PredictorConfig; keywords override its fields (max_training_pairs=, max_iterations=).
    """
def train_model(takes: list[tuple[str, str]], options: TrainOptions | None = None, log: typing.Any = None, progress: typing.Any = None, keep_motion_from: Model = None, keep_speech_from: Model = None, **kwargs) -> Model:
    """
    Trains a model from [(bvh, audio or '')] takes ('' = motion only). options: TrainOptions; keywords
    override its fields (gpdm=GpdmConfig(latent_dim=4), annotation=AnnotationConfig(scheme='activity'),
    gpdm_validation_poses=DEFAULT_EARLY_STOPPING_POSES for held-out early stopping, ...). keep_motion_from /
    keep_speech_from: train only the other half. Runs without the GIL; progress may return False to cancel
    (raises Cancelled, nothing returned).
    """
def world_positions(motion: Motion) -> typing.Annotated[numpy.ndarray, numpy.float64]:
    """
    Forward kinematics: [F][J][3] world joint positions (End Sites included).
    """
def world_rotations(motion: Motion) -> typing.Annotated[numpy.ndarray, numpy.float64]:
    """
    [F][J][4] world joint rotations as quaternions (w, x, y, z).
    """
def write_bvh(path: str, motion: Motion, precision: int = 6) -> None:
    """
    Writes a BVH file atomically.
    """
DECODINGS: tuple = ('capture', 'gp-mean')
DEFAULT_EARLY_STOPPING_POSES: int = 300
GESTURE_AMOUNT_MAX: float = 1.0
GESTURE_AMOUNT_MIN: float = -1.0
MAX_SAMPLE_MAGNITUDE: float = 10000.0
SEND_MARGIN_S: float = 0.005
SILENT_INPUT_S: float = 1.0
SOUND_INPUT_BUILT: bool = True
STREAM_PRESETS: list = ['default', 'low']
__version__: str = '0.1.0'
