"""Request and response bodies (pydantic), apart from the tables.

Named ``XCreate`` (what a client sends), ``XPublic`` (what the service
returns) and ``XsPublic`` (a page of them), after the FastAPI full-stack
template.  Every field has a description: it is the API's documentation.
"""
from __future__ import annotations

from datetime import datetime
from decimal import Decimal
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PlainValidator, StrictInt, WithJsonSchema, field_validator

__all__ = [
    "Number", "ParameterValue", "HealthPublic", "ParameterSpec", "FeaturePublic", "FeaturesPublic",
    "DatasetPublic", "DatasetsPublic", "DatasetDocumentPublic", "PointsPublic", "ReferencePublic",
    "SoftwareInfo", "MPECreate", "EvaluationCreate", "MeasurePublic", "EvaluationPublic", "EvaluationsPublic",
    "ParticipantPublic", "TestRunCreate", "TestRunDatasetPublic", "TestRunPublic", "ResultCreate",
    "TestRunResultsCreate", "TestRunReportPublic", "FitCreate", "FitPublic", "SignatureInfo", "SignedCertificatePublic",
    "KeyPublic", "KeysPublic",
]

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
FiniteDecimal = Annotated[Decimal, Field(allow_inf_nan=False)]


def _kept_number(v):
    # as parsed: a JSON number stays a reference.numerics.numbers.JSONNumber (the binary64 double it denotes), a string
    # stays a string (its written digits); the reference library checks their values with one sentence each
    if isinstance(v, bool) or not isinstance(v, (int, float, Decimal, str)):
        raise ValueError("must be a JSON number or a decimal string")
    return v


Number = Annotated[
    Union[StrictInt, FiniteDecimal, str],
    PlainValidator(_kept_number),
    WithJsonSchema({"anyOf": [{"type": "number"}, {"type": "string"}],
                    "description": "A JSON number (the binary64 double it denotes) or a decimal string (every digit "
                                   "you give counts)."}),
]
NumbersRule = Literal["binary64", "decimal"]
_NUMBERS_DESCRIPTION = (
    "How the parameters' numbers are read. Absent: a JSON number is the binary64 double it denotes (RFC 8259 §6), "
    "known to half an ulp of that double however few digits it is written with, and a decimal string counts at its "
    "written digits. 'binary64': strings too are read as the doubles they denote (for formats that force strings: "
    "NIST .fit files, TraCIM XML, CSV exports of doubles). 'decimal': every number counts at its written digits.")
# a flat's directions (issue 15) are rows of numbers
ParameterValue = Union[Number, list[Number], list[list[Number]]]


class HealthPublic(BaseModel):
    status: Literal["ok"] = Field(description="Always 'ok' when the service answers.")
    version: str = Field(description="The service's version.")


class ParameterSpec(BaseModel):
    name: str = Field(description="Canonical parameter name, e.g. 'center'.")
    length: int = Field(description="Number of components; 0 for a scalar.")
    kind: Literal["position", "direction", "length", "angle", "coefficients"] = Field(
        description="What the parameter is ('coefficients': a paraboloid's six, of different units).")
    description: str = Field(description="What the parameter means, with its conventions.")


class FeatureForm(BaseModel):
    names: list[str] = Field(description="The parameter names that together give the feature, e.g. ['center', 'diameter'].")
    description: str = Field(description="What this form is and how it maps to the canonical parameters.")


class FeaturePublic(BaseModel):
    name: str = Field(description="Feature name, e.g. 'sphere'.")
    dim: int = Field(description="Coordinates per point (2 or 3); for the n-D features (hyperplane, hypersphere) the fewest they take, 4.")
    max_dim: int | None = Field(default=None, description="n-D features only: the most coordinates per point they take (32); "
                                "a result's vectors have as many entries as the points have coordinates.")
    min_points: int = Field(description="Fewest points that determine the feature.")
    criteria: list[str] = Field(description="Fit criteria with a certified reference for this feature.")
    parameters: list[ParameterSpec] = Field(description="The canonical parameters (the form references are published in).")
    forms: list[FeatureForm] = Field(description="Every accepted set of parameter names for a result, the canonical one "
                                                 "first (docs/conventions.md, 'Accepted alternative forms').")
    conventions: list[str] = Field(description="Values a result's 'convention' may take for this feature: 'fitref', "
                                               "and 'tracim' for a cone whose direction points toward the apex.")
    measures: list[str] = Field(description="The comparison measures reported for this feature.")
    criterion_parameters: dict[str, list[ParameterSpec]] = Field(
        default_factory=dict, description="Parameters a criterion adds to the canonical ones (for the hyperplane's height: puts in their place), by criterion: "
        "'zone' for minimum_zone (docs/conventions.md, 'Contact-based criteria').")


class FeaturesPublic(BaseModel):
    data: list[FeaturePublic] = Field(description="Every feature the service knows.")
    count: int = Field(description="Number of features.")


class DatasetPublic(BaseModel):
    id: str = Field(description="Dataset identifier, e.g. 'sphere-average-007'.")
    suite: str = Field(description="Suite the dataset belongs to ('open', 'stress', 'scale', 'scanned', 'nist', 'blind', …).")
    feature: str = Field(description="The feature fitted to the points.")
    criterion: str = Field(description="The fit criterion of the reference.")
    coordinates: str = Field(description="What a point row is: 'cartesian' coordinates, or 'polar' range readings "
                                         "d, φ, θ (mm, radians: range, azimuth, elevation from the x-y plane) of a "
                                         "scanner at the origin.")
    difficulty: str | None = Field(description="'lower', 'average' or 'higher' (NIST StRD style), if graded.")
    units: str = Field(description="Units of the coordinates.")
    n_points: int = Field(description="Number of points.")
    points_sha256: str = Field(description="SHA-256 of the points written one per line, coordinates joined by commas.")
    blind: bool = Field(description="True for a test run's blind dataset (reference withheld until results are in).")


class DatasetsPublic(BaseModel):
    data: list[DatasetPublic] = Field(description="This page of matching datasets.")
    count: int = Field(description="How many datasets match the filters in all.")
    limit: int = Field(description="Page size used.")
    offset: int = Field(description="Offset of this page.")


class DatasetDocumentPublic(BaseModel):
    """The dataset file as published.

    A blind dataset whose test run is still open shows only id, suite, feature, criterion, coordinates, units,
    difficulty, n_points, points_sha256 and points: its description, design and reference come once the run's
    results are in.
    """

    model_config = ConfigDict(extra="allow")
    id: str = Field(description="Dataset identifier.")
    feature: str = Field(description="The feature fitted to the points.")
    criterion: str = Field(description="The fit criterion of the reference.")
    points_sha256: str = Field(description="SHA-256 of the points as text.")
    points: list[list[str]] = Field(description="The points, coordinates as decimal strings (taken as exact).")
    reference: dict[str, Any] | None = Field(default=None, description="The certified reference fit (absent for blind datasets).")


class PointsPublic(BaseModel):
    dataset_id: str = Field(description="Dataset identifier.")
    dim: int = Field(description="Coordinates per point.")
    coordinates: str = Field(description="'cartesian', or 'polar' range readings of a scanner at the origin.")
    columns: list[str] = Field(description="What each column is: x, y(, z), x1 … xn for n-D points, or d, phi, theta (mm, radians).")
    points_sha256: str = Field(description="SHA-256 of the points as text (equal to the SHA-256 of the CSV download).")
    points: list[list[str]] = Field(description="The points, coordinates as decimal strings.")


class ReferencePublic(BaseModel):
    """The certified reference fit of a dataset."""

    model_config = ConfigDict(extra="allow")
    dataset_id: str = Field(description="Dataset identifier.")
    feature: str = Field(description="The feature.")
    criterion: str = Field(description="The fit criterion.")
    parameters: dict[str, Any] = Field(description="Canonical reference parameters, decimal strings.")
    bounds: dict[str, Any] = Field(default_factory=dict, description="Same shape: bound on |published − exact minimiser|.")
    certified_digits: int | None = Field(default=None, description="Certified significant digits of every parameter.")


class SoftwareInfo(BaseModel):
    name: str = Field(min_length=1, max_length=200, description="Name of the fitting software tested.")
    version: str = Field(default="", max_length=100, description="Its version.")

    @field_validator("name", "version")
    @classmethod
    def _shown_as_sent(cls, v: str, info):
        from .security import name_problem

        problem = name_problem(f"the software's {info.field_name}", v)
        if problem:
            raise ValueError(problem)
        return v


class ParticipantPublic(BaseModel):
    id: int = Field(description="Participant number.")
    name: str = Field(description="Participant name.")
    created_at: datetime = Field(description="When the participant was registered.")


class FitCreate(BaseModel):
    feature: str = Field(description="Feature to fit, e.g. 'sphere' (see GET /v1/features; 'paraboloid' is "
                                     "z = p1 x² + p2 xy + p3 y² + p4 x + p5 y + p6, criterion 'height' only; "
                                     "'hyperplane', 'hypersphere' and 'flat' take points of 4 to 32 coordinates).",
                         examples=["sphere"])
    criterion: str | None = Field(default=None, description="Fit criterion (default: the feature's first in GET "
                           "/v1/features, 'orthogonal' but 'height' for the paraboloid): 'orthogonal'; 'projected' (circle3d); "
                           "'directional' (sphere); 'height' (line2d, plane, hyperplane, paraboloid: offsets along the "
                           "last coordinate); 'squared_lengths' or 'quadratic_coefficients' (circle2d, sphere, "
                           "hypersphere: algebraic fits); "
                           "'quadratic_form' (ellipse, ellipsoid: the algebraic residual of the ellipse's equation); "
                           "'minimum_zone', 'minimum_circumscribed', 'maximum_inscribed' where GET /v1/features lists them. "
                           "See /conventions, 'Fit criteria'.")
    points: list[list[Number]] = Field(description="The points; each a list of 2 or 3 coordinates, 4 to 32 for 'hyperplane' and 'hypersphere' (the points' width is their dimension), or, with coordinates 'polar', the range readings d, phi, theta; taken as exact decimals.")
    coordinates: Literal["cartesian", "polar"] = Field(
        default="cartesian",
        description="'cartesian' rows, or 'polar' range readings d, phi, theta (mm, radians: range, azimuth, elevation "
                    "from the x-y plane) of a scanner at the origin, for a sphere by the orthogonal or directional criterion.")
    radius: Number | None = Field(default=None, description="A known sphere radius, held fixed (range-data spheres); fitted when omitted.")
    digits: int = Field(default=30, ge=1, le=200, description="Significant digits to certify.")
    sigma: FiniteFloat | None = Field(default=None, gt=0, description="Coordinate standard uncertainty for the covariance (the range's, for polar rows); estimated from the residuals when omitted.")
    dimension: int | None = Field(default=None, description="A flat's dimension k (1 to n − 2 for points of n coordinates); required for a flat, refused for every other feature.")


class FitPublic(BaseModel):
    """The certified reference fit (``reference.fitting.fit.FitResult.to_dict()``)."""

    model_config = ConfigDict(extra="allow")
    feature: str = Field(description="The feature fitted.")
    criterion: str = Field(description="The fit criterion.")
    n_points: int = Field(description="Number of points fitted.")
    parameters: dict[str, Any] = Field(description="Canonical parameters, decimal strings.")
    bounds: dict[str, Any] = Field(description="Same shape: verified bound on |published − exact minimiser|.")
    certified_digits: int = Field(description="Certified significant digits (minimum over the parameters).")
    status: str = Field(description="'certified', 'uncertified', 'not-a-minimum' or 'not-converged'.")
    message: str = Field(description="What the status means for this fit.")
    optimality: Literal["global", "local"] | None = Field(
        default=None, description="Contact-based criteria only: 'global' when the optimum over all features of the "
        "type is proven, 'local' when the contacts' optimality conditions are proven (a strict local optimum).")
    contacts: dict[str, Any] | None = Field(
        default=None, description="Contact-based criteria only: the indices of the points deciding the optimum, "
        "lower bounds of their multipliers, a lower bound of the margin of every other point, and the certificate.")


class MPECreate(BaseModel):
    """Maximum permissible errors, one per kind of measure (ISO 14253-1 verdicts use them)."""

    length: Number | None = Field(default=None, description="MPE of length measures (separation, radius differences), data units.")
    angle: Number | None = Field(default=None, description="MPE of angle measures (tilt, apex angle difference), radians.")


class EvaluationCreate(BaseModel):
    dataset_id: str = Field(max_length=120, description="The dataset the result was computed on.")
    parameters: dict[str, ParameterValue] = Field(
        description="The fitted parameters: the canonical ones of GET /v1/features (or an accepted alternative such as "
                    "'diameter'). What a number means: a JSON number is the binary64 double it denotes, known to "
                    "half an ulp of that double (RFC 8259 §6; what json.dumps, JavaScript and serde write), so "
                    "\"normal\": [0, 0, 1] is (0, 0, 1) to about 1e-16, not to ±0.5; a number with more than 17 "
                    "significant digits, and a decimal string, count at their written digits (half a unit in the "
                    "last place: \"1.0\" is 1 ± 0.05). 'numbers' changes the rule."
    )
    numbers: NumbersRule | None = Field(default=None, description=_NUMBERS_DESCRIPTION)
    convention: Literal["fitref", "tracim"] = Field(
        default="fitref", description="'tracim' when a cone's direction points toward its apex."
    )
    mpe: MPECreate | None = Field(default=None, description="Tolerances for a verdict; no verdict without them.")
    software: SoftwareInfo | None = Field(default=None, description="The software that produced the result.")


class MeasurePublic(BaseModel):
    model_config = ConfigDict(extra="allow")
    value: str = Field(description="The measure, submission against reference (decimal string).")
    uncertainty: str = Field(description="Standard uncertainty u of the value.")
    expanded_uncertainty: str | None = Field(default=None, description="U = k·u, used by the verdict.")
    bound: str = Field(description="Guaranteed bound: |exact measure − value| ≤ bound.")
    unit: str = Field(description="Unit of value, uncertainty and bound (data units or rad).")
    mpe: str | None = Field(description="The MPE the measure was judged against, if any.")
    verdict: str | None = Field(description="'conformance', 'non-conformance', 'undecided', or null without an MPE.")
    noise_uncertainty: str | None = Field(
        default=None, description="Standard uncertainty of the measure propagated from the data's noise (for range "
                                  "data, the range noise) through the reference's covariance; null when not propagated "
                                  "for this measure (or the parameter is known). Absent without a reference covariance.")
    deviation_to_noise: str | None = Field(
        default=None, description="|value| / noise_uncertainty: the software's numerical error against the "
                                  "measurement's own.")
    bound_reference: str | None = Field(default=None, description="The half-width from the reference's certified bounds alone.")
    bound_quantization: str | None = Field(
        default=None, description="The half-width from the submission's own rounding alone (its quantization box).")
    dominant_source: str | None = Field(
        default=None, description="The largest source of the uncertainty: 'reference bound', or 'quantization of "
                                  "parameters.<name>' (that submitted parameter's rounding); null when both are 0.")
    why_undecided: str | None = Field(
        default=None, description="For an undecided verdict, one sentence: why (U not below the MPE, or |value| "
                                  "within U of it), the dominant source, and what to do; otherwise null.")


class MeasurementNoisePublic(BaseModel):
    noise: str = Field(description="What the propagated noise is: 'range noise' for scanner data, else 'coordinate noise'.")
    sigma: str | None = Field(description="The noise standard deviation σ of the reference covariance.")
    sigma_source: str | None = Field(description="'stated' or 'residuals' (estimated from the fit's residuals).")
    largest_ratio: str | None = Field(description="The largest deviation_to_noise over the measures.")
    assessment: str = Field(description="Whether the software's deviation matters beside the measurement's own (never "
                                        "'does not matter' for a non-conforming result), followed by "
                                        "deviation_assessment when there is one.")


class SubmissionPublic(BaseModel):
    parameters: dict[str, Any] = Field(description="The parameters as received: decimal strings as written, JSON "
                                                   "numbers as the doubles they denote (more than 17 digits: as strings).")
    numbers: str | None = Field(default=None, description="The submission's 'numbers' rule, when it gave one.")
    convention: str = Field(description="The cone convention of the parameters.")
    mpe: dict[str, Any] | None = Field(description="The MPEs as received.")


class EvaluationPublic(BaseModel):
    """The comparison report (as ``fitref compare --json`` prints it) with the stored evaluation's id."""

    model_config = ConfigDict(extra="allow")
    id: str = Field(description="Evaluation identifier.")
    dataset_id: str = Field(description="The dataset scored on.")
    feature: str = Field(description="The feature.")
    criterion: str = Field(description="The fit criterion of the reference.")
    measures: dict[str, MeasurePublic] = Field(description="Each comparison measure with uncertainty, bound and verdict.")
    digits: dict[str, Any] = Field(description="Digits of agreement per canonical parameter (log relative error).")
    objective_excess: str | None = Field(
        description="Relative, not absolute: (E_T − E_R)/E_R, with E = Σ d_i² the sum of the squared orthogonal "
                    "distances of the data points (the criterion's) to the submission (E_T) and to the reference "
                    "(E_R, the minimum). About 0 for a near-minimiser of the same objective; large for a different "
                    "answer.")
    deviation_kind: str | None = Field(
        default=None, description="'numerical error' when the result is a near-minimiser of the same objective "
                                  "(objective_excess × (n − p) ≤ 25: within five noise standard deviations of the "
                                  "minimum), 'different answer' otherwise (another criterion, another local minimum, "
                                  "an unrefined model); null when it cannot be told (exact data, identical results).")
    deviation_assessment: str | None = Field(default=None, description="One sentence saying which, and why.")
    verdict: str | None = Field(description="Overall verdict, or null without MPEs.")
    warnings: list[str] = Field(description="Things a metrologist should know about this score.")
    measurement_noise: MeasurementNoisePublic | None = Field(
        default=None, description="The deviations set against the uncertainty propagated from the data's noise "
                                  "(present when the reference carries a covariance).")
    created_at: str = Field(description="When the evaluation was stored (UTC, ISO 8601).")
    points_sha256: str = Field(description="Hash of the dataset's points at scoring time.")
    software: SoftwareInfo | None = Field(description="The software named by the submitter.")
    test_run_id: str | None = Field(description="The test run this evaluation belongs to, if any.")
    submission: SubmissionPublic = Field(description="What was submitted.")


class EvaluationsPublic(BaseModel):
    data: list[EvaluationPublic] = Field(description="This page of evaluations.")
    count: int = Field(description="How many there are in all.")
    limit: int = Field(description="Page size used.")
    offset: int = Field(description="Offset of this page.")


class TestRunCreate(BaseModel):
    __test__ = False
    features: list[str] = Field(min_length=1, max_length=12, description="Features to test, e.g. ['sphere', 'cylinder'].")
    datasets_per_feature: int = Field(default=2, ge=1, le=10, description="Blind datasets per feature.")
    difficulty: Literal["lower", "average", "higher"] = Field(default="average", description="Difficulty of the datasets.")
    criteria: dict[str, str] = Field(
        default_factory=dict,
        description="The fit criterion per feature, e.g. {'sphere': 'directional'} or {'sphere': 'squared_lengths', "
        "'line2d': 'height'}; a feature not named here is tested with its default criterion (the first of its "
        "criteria in GET /v1/features: orthogonal, or height for the paraboloid).",
    )
    mpe: MPECreate | None = Field(default=None, description="The tolerances claimed for the software, fixed before it sees the data.")
    data: Literal["designed", "scanned"] = Field(
        default="designed",
        description="'designed': datasets built by the null-space method like the open suite's; 'scanned': "
                    "simulated scans of sphere targets like the scanned suite's (polar range readings d, phi, theta; "
                    "spheres only, by the orthogonal or the directional criterion).")


class TestRunDatasetPublic(BaseModel):
    __test__ = False
    id: str = Field(description="Blind dataset identifier.")
    feature: str = Field(description="The feature to fit.")
    criterion: str = Field(description="The fit criterion.")
    coordinates: str = Field(description="'cartesian', or 'polar' range readings d, phi, theta (mm, radians) of a scanner at the origin.")
    units: str = Field(description="Units of the coordinates.")
    n_points: int = Field(description="Number of points.")
    points_sha256: str = Field(description="SHA-256 of the points as text.")
    points: list[list[str]] = Field(description="The points, decimal strings.")
    flat_dimension: int | None = Field(default=None, description="A flat's dimension k, to be fitted (flat datasets only).")


class TestRunPublic(BaseModel):
    __test__ = False
    id: str = Field(description="Test run identifier.")
    status: Literal["open", "completed"] = Field(description="'open' until the results are in, then 'completed'.")
    created_at: datetime = Field(description="When the run was ordered.")
    completed_at: datetime | None = Field(description="When the results were received.")
    difficulty: str = Field(description="Difficulty of the datasets.")
    mpe: dict[str, Any] | None = Field(description="The tolerances claimed when the run was ordered.")
    datasets: list[TestRunDatasetPublic] = Field(description="The blind datasets (points only).")


class ResultCreate(BaseModel):
    dataset_id: str = Field(max_length=120, description="A blind dataset of this run.")
    parameters: dict[str, ParameterValue] = Field(description="The fitted parameters, as for POST /v1/evaluations.")
    convention: Literal["fitref", "tracim"] = Field(default="fitref", description="'tracim' for cones given toward the apex.")
    numbers: NumbersRule | None = Field(default=None, description=_NUMBERS_DESCRIPTION)


class TestRunResultsCreate(BaseModel):
    __test__ = False
    software: SoftwareInfo = Field(description="Name and version of the software that produced the results.")
    results: list[ResultCreate] = Field(min_length=1, description="One result for every dataset of the run.")


class TestRunReportPublic(BaseModel):
    __test__ = False
    model_config = ConfigDict(extra="allow")
    test_run_id: str = Field(description="The test run.")
    participant: str = Field(description="Who ordered the run.")
    software: SoftwareInfo = Field(description="The software tested.")
    created_at: str = Field(description="When the run was ordered.")
    completed_at: str = Field(description="When the results were received.")
    mpe: dict[str, Any] | None = Field(description="The tolerances claimed.")
    verdict: str | None = Field(description="Overall verdict over every dataset, or null without MPEs.")
    evaluations: list[EvaluationPublic] = Field(description="The evaluation of each result, with references now revealed.")
    certificate_sha256: str = Field(description="SHA-256 of the RFC 8785 (JSON Canonicalization Scheme) form, UTF-8, of "
                                                "this report without this field.")


class SignatureInfo(BaseModel):
    algorithm: Literal["Ed25519"] = Field(description="The signature algorithm.")
    key_id: str = Field(description="The signing key: first 16 hex digits of the SHA-256 of its raw public key (GET /v1/keys).")
    signed: str = Field(description="What the signature covers: the RFC 8785 canonical form of the 'certificate' member, UTF-8.")
    value: str = Field(description="The detached Ed25519 signature, base64.")


class SignedCertificatePublic(BaseModel):
    """A signed test-run certificate: verify it offline with ``fitref verify CERT.json --key KEY`` or ``--server URL``."""

    certificate: dict[str, Any] = Field(
        description="The signed content: format, serial, issued_at, issuer (service, version, url, key_id), "
                    "test_run_id, participant, software, difficulty, data, mpe, verdict, attests, datasets (each with "
                    "points_sha256, reference and submitted values, verdict), report, chain (previous_sha256), "
                    "signature_scheme.")
    signature: SignatureInfo = Field(description="The detached signature over the certificate's canonical form.")


class KeyPublic(BaseModel):
    key_id: str = Field(description="Key identifier, as certificates name it.")
    algorithm: Literal["Ed25519"] = Field(description="The signature algorithm.")
    public_key: str = Field(description="The raw 32-byte Ed25519 public key, base64.")
    public_key_pem: str = Field(description="The same key as PEM (SubjectPublicKeyInfo), for `fitref verify --key`.")
    created_at: datetime = Field(description="When the service first recorded the key.")
    current: bool = Field(description="True for the key this service signs new certificates with.")


class KeysPublic(BaseModel):
    data: list[KeyPublic] = Field(description="Every key the service has signed certificates with, oldest first.")
    count: int = Field(description="How many.")
