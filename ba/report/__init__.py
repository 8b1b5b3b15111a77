"""What an adjustment gives, for people and for programs: ``report.txt``, ``report.json``, CSV
tables, plots.

The report is made from ``ba.adjustment.AdjustmentResult`` alone, in three layers:

* ``result.to_dict()`` is the content of ``report.json``: plain numbers, lists and strings
  (NaN and infinity become ``null``), the schema below;
* ``report_text(result)`` (``ba.report.text``) renders that same dictionary for people, in the
  manner of DBAT's report (provenance, problems, σ0, counts, every exterior orientation value
  ± σ, points, residuals, control and check points), so the text and the JSON cannot disagree;
* ``write_report(result, out_dir)`` (``ba.report.files``) writes both, the CSV tables
  (``ba.report.tables``), the plots of a self-calibration (``ba.report.plots``) and the adjusted
  block (``block/``, the block format, adjustable again) into ``out_dir``, whole or not at all.

Inside everything is metres and radians (``AdjustmentResult``); angles leave in ``unit``
through ``ba.conventions.units``. Standard deviations are those of the result: σ0² (JᵀWJ)⁻¹, scaled by
the a-posteriori variance factor, as DBAT prints them. A residual is projection − measurement
(after the distortion correction) in pixels, in the axes of the block's ``x_px, y_px``
columns (x right, y down); the RMS of a point or an image is DBAT's: the RMS over its marks
of the residual *length*, √(mean(rx² + ry²)).

report.json, schema ``ba-report/1``
-----------------------------------

==========================  ==================================================================
key                         value
==========================  ==================================================================
``schema``                  ``"ba-report/1"``
``schema_version``          ``"1.1"``: a key added is a minor step, a key changed a major one
``block``                   the block's name
``object_frame``            the object frame's name (free text of block.toml)
``sigma0``                  σ0, the a-posteriori standard deviation of unit weight
``sigma0_px``               σ0 × the smallest image σ (DBAT's "Sigma0 (pixels)")
``redundancy``              observations − unknowns (int)
``converged``               bool; false for a run stopped by a rank defect or the iteration limit
``reason``                  why the iteration stopped, in words
``iterations``              int
``history``                 list of {``iteration``, ``cost`` (½ Σ whitened residual²), ``step``
                            (‖A δ‖², the χ² change the step predicts), ``lambda`` (Marquardt's λ,
                            0 for a Gauss-Newton step)}
``rotation``                the unknowns of the run: ``"manifold"`` or a parameterisation's name
``zero``                    zero attitude of the reported angles (``aerial``, ``terrestrial``)
``unit``                    unit of every reported angle and angle σ (``rad``, ``deg``, ``gon``)
``angles_parameterisation`` {``name``, ``zero``, ``parameters`` (names in order, e.g.
                            ``["kappa", "phi", "omega"]``), ``angular`` (bool: false for
                            Rodrigues and quaternion, whose parameters are dimensionless and
                            ignore ``unit``), ``unit`` (or null), ``matrix``
                            (``"M = R_photo_from_object"``)}
``datum``                   {``choice`` (``control``, ``minimal``), ``description``}
``observations``            counts by group (``image_coordinates``, ``control_coordinates``,
                            ``exterior_orientation``, ...) and ``total``
``unknowns``                counts by group (``exterior_orientation``, ``object_points``, ...)
                            and ``total``
``images``                  list, in block order, of {``name`` (image id), ``file`` (only where
                            the block names the image file), ``camera``, ``center`` [X0, Y0, Z0]
                            m, ``angles`` [3 angles in the order of the sequence's name, in
                            ``unit``; or the parameters of a non-angle parameterisation],
                            ``sigma_center`` [3] m, ``sigma_angles`` [3 or 4] in ``unit``
                            (0 for a component held by the datum, σ 0 a priori),
                            ``correlations`` (list of {``parameters`` [a, b], ``r``} with
                            |r| > 0.95 among X0, Y0, Z0 and the angles), ``points`` (marks in
                            the image), ``rms_px``, ``max_residual_px``,
                            ``max_residual_point``, ``singularity_distance`` (from the
                            singularity of the reported parameterisation, in ``unit``; null
                            where it has none)}
``points``                  list, in block order, of {``id``, ``role``, ``label`` (only where
                            given), ``X``, ``Y``, ``Z`` m (adjusted), ``sigma`` [σX, σY, σZ] m
                            (null where fixed or not computed), ``rays``, ``rms_px``,
                            ``max_residual_px``, ``correlations`` (only where |r| > 0.95
                            among X, Y, Z)}
``control_points``          list of {``id``, ``label``, ``kind`` (full, planimetric, height,
                            fixed, ...), ``dX``, ``dY``, ``dZ`` m = adjusted − surveyed for the
                            controlled components (null for the others), ``surveyed``,
                            ``sigma_surveyed``, ``adjusted``, ``sigma``, ``rays``}
``control_point_rms``       {``dX``, ``dY``, ``dZ`` (RMS per component over the points where
                            it is controlled), ``xyz`` (RMS of the 3-D length over the fully
                            controlled points, DBAT's "RMS ... from N items"), ``count``}
``check_points``            list of {``id``, ``label``, ``dX``, ``dY``, ``dZ`` m = adjusted −
                            surveyed, ``dXY``, ``dXYZ``, ``surveyed``, ``adjusted``, ``sigma``,
                            ``rays``}
``check_point_rms``         {``dX``, ``dY``, ``dZ``, ``xy``, ``xyz``, ``count``} m (``xyz``:
                            RMS of the 3-D differences, DBAT's check point "RMS")
``residuals``               {``overall_rms_px``, ``marks``, ``max_mark`` {``value_px``,
                            ``point``, ``image``}, ``min_point_rms`` / ``max_point_rms``
                            {``value_px``, ``point``, ``images``}, ``min_image_rms`` /
                            ``max_image_rms`` {``value_px``, ``image``, ``points``}}: the keys
                            of ``reference.json``'s ``residuals``
``point_precision``         {``min_total_sigma``, ``max_total_sigma`` {``value``, ``point``}
                            (√(σX² + σY² + σZ²), DBAT's "total standard deviation"), ``max_sigma_X`` / ``_Y`` / ``_Z`` {``value``,
                            ``point``}, ``points_with_correlation_above_95``}
``georeferencing``          (only for a free network with 3 or more fully controlled points) the
                            similarity from the adjusted frame onto their surveyed coordinates:
                            {``transform`` {``scale``, ``R_target_from_source``,
                            ``translation_m``, ``covariance_parameters``, ``covariance``,
                            ``rms_m``, ``sigma0``}, ``fitted_on`` (ids), ``control_residuals``
                            and ``check_points`` (lists of {``id``, ``d_m``}: transformed −
                            surveyed), ``check_point_rms`` {``dX``, ``dY``, ``dZ``, ``xyz``,
                            ``count``}}
``reliability``             (the bulk path with covariances, without IMU and GNSS observations;
                            issue 15) {``global_test`` {``vtpv``, ``redundancy``, ``alpha``,
                            ``lower``, ``upper``, ``passed``}, ``alpha0``, ``beta0``, ``delta0``,
                            ``w_critical``, ``t2_critical``, ``marks_failing`` (2-D test above
                            its critical value), ``redundancy_sum`` (Σ r_i of every observation:
                            the redundancy), ``largest`` and ``weakest`` (lists of {``image``,
                            ``point``, ``t2``, ``w``, ``redundancy``, ``mdb_px``}: the marks of
                            largest 2-D test value and of smallest redundancy numbers)}
``singular_images``         names of the images whose rotation unknowns are at or near the
                            singularity of the run's parameterisation (a rank defect)
``angles_near_singularity`` names of the images whose *reported* angles are within
                            ``singular_threshold_gon`` of their singularity (a manifold run
                            reported in a sequence: only the sum or difference of the first and
                            third angle is meaningful there)
``boresight``               (only with IMU attitudes and an estimated boresight) the first
                            camera's: {``camera``, ``sequence``, ``unit``, ``parameters``,
                            ``angles``, ``sigma_angles``, ``correlation`` (3 x 3),
                            ``R_photo_from_imu`` (with the nominal mounting), ``a_priori``
                            (free, weighted)}; ``boresights``: the list over all cameras
``lever_arm``               (only where estimated) {``camera``, ``frame`` (photo, imu),
                            ``value_m`` (the antenna's position from the projection centre),
                            ``sigma_m``, ``correlation``}; ``lever_arms``: all cameras
``strips``                  (only with GNSS strip unknowns) {``model``, ``strips``: list of
                            {``strip``, ``shift`` m, ``sigma_shift``, ``drift`` m/s,
                            ``sigma_drift``}}
``imu_residuals``           {``frame``, ``angles`` (names), ``unit``, ``rms``, ``images``: list of
                            {``image``, ``residual`` (adjusted − measured, wrapped, in the
                            measured convention), ``normalised`` (residual / σ)}}
``gnss_residuals``          {``rms_m``, ``images``: list of {``image``, ``residual_m``
                            (adjusted − measured antenna), ``normalised``}}
``interior_orientation``    (only with self-calibration) per camera id: {``estimated`` (short
                            names), ``names``, ``values``, ``sigma``, ``units`` (parallel
                            lists of every parameter), ``parameters``: list of {``name``, ``value``, ``sigma``
                            (null where not estimated), ``unit`` (mm, mm^-2, ..., 1),
                            ``estimated``, ``significance`` {``t``, ``critical_t_95``,
                            ``significant``, ``p_value``} (distortion and affinity)},
                            ``correlations`` (pairs above 95 %), ``correlation_matrix``,
                            ``correlated_with_exterior_orientation`` (list of {``parameter``,
                            ``image``, ``exterior``, ``r``} above 95 %)}
``rank``                    (with self-calibration; {} for the OpenCV form) {``unknowns``, ``structural_rank``,
                            ``numerical_rank``, ``rank_deficiency``, ``null_space`` (the
                            unknowns in it), ``undetermined_interior_orientation`` (list of
                            {``camera``, ``parameter``, ``variance_inflation``,
                            ``multiple_correlation``}), ``eigenvalue_ratio``}
``warnings``                list of texts: the adjustment's, and the report's (correlations)
``initial_values``          how the start values were found (the adjustment's words)
``provenance``              {``ba_version``, ``gtsam_version``, ``numpy_version``,
                            ``python_version``, ``platform``, ``input`` (null, or {``folder``, ``sha256``,
                            ``files`` {name: sha256}}), ``options`` (every field of
                            ``AdjustOptions``), ``created`` (ISO 8601 date, UTC)}
``timings_s``               seconds by phase (the adjustment's ``seconds``), ``peak_memory_mb``
                            (the process's peak resident set size at the end), ``iterations``
                            (seconds of each iteration) and ``report`` (making the report)
==========================  ==================================================================

``provenance.created`` and ``timings_s`` are the only values that differ between two runs of
the same block with the same options.

The input's ``sha256`` is that of the ``sha256sum`` listing of the files the block reads
(``block.toml`` and the tables of its ``[files]``), sorted by name:
``cd BLOCK && sha256sum $(printf '%s\\n' block.toml cameras.csv ... | sort) | sha256sum``.
"""


from ba.report.files import REPORT_FILES, check_out_dir, json_text, readjustable_block, report_content, write_report
from ba.report.plots import calibration_plots
from ba.report.reference import reference_differences
from ba.report.tables import csv_tables
from ba.report.text import report_text, summary_text, text_from_dict

__all__ = [
    "REPORT_FILES",
    "report_text",
    "text_from_dict",
    "summary_text",
    "csv_tables",
    "readjustable_block",
    "json_text",
    "check_out_dir",
    "report_content",
    "write_report",
    "calibration_plots",
    "reference_differences",
]
