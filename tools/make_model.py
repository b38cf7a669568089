#!/usr/bin/env python3
"""Build the example Processing models in resources/models/ with QGIS's model API
(run with Debian's /usr/bin/python3; QGIS 3.22).

* profileshift_significant_shifts.model3: "Run a survey file" -> "Displacement
  vectors from shifts" -> native:extractbyexpression keeping the vectors whose
  horizontal shift exceeds a threshold (mm) or k times its standard error (sqrt
  of the trace of the plan covariance).  Parameters: survey (file),
  threshold_mm, k_sigma, exaggeration.  Outputs: benchmarks, vectors,
  significant (selected vectors).
* profileshift_significant_velocities.model3: "Run a many-series survey file"
  -> its velocities -> native:extractbyexpression keeping the benchmarks whose
  velocity is significant at the level alpha (the field significant_v).
  Parameters: survey (file, profileshift/2), alpha, exaggeration.  Outputs:
  series, series_vectors (temporal), velocities, significant_velocities, and the
  history pictures folder.

Usage: QT_QPA_PLATFORM=offscreen /usr/bin/python3 tools/make_model.py [OUTDIR]
"""

import sys
from pathlib import Path

import qgis_session  # tools/, next to this script

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DIR = ROOT / "resources" / "models"
EXPRESSION = ("'\"d_horizontal_mm\" > ' || to_string(@threshold_mm) || "
              "' OR \"d_horizontal_mm\" > ' || to_string(@k_sigma) || "
              "' * sqrt(\"cov_EE_mm2\" + \"cov_NN_mm2\")'")


def build_model():
    """The model of profileshift_significant_shifts.model3."""
    from qgis.core import (
        QgsProcessingModelAlgorithm,
        QgsProcessingModelChildAlgorithm,
        QgsProcessingModelChildParameterSource as Src,
        QgsProcessingModelOutput,
        QgsProcessingModelParameter,
        QgsProcessingParameterFile,
        QgsProcessingParameterNumber,
    )
    from qgis.PyQt.QtCore import QPointF

    m = QgsProcessingModelAlgorithm("Significant benchmark shifts", "profileshift",
                                    "profileshift_significant_shifts")
    m.setHelpContent({
        "ALG_DESC": "Template: reduce a survey file (profileshift/1), draw its displacement "
                    "vectors and keep those larger than threshold_mm or than k_sigma times "
                    "their standard error sqrt(cov_EE + cov_NN). Shifts are current minus "
                    "reference epoch, mm.",
        "survey": "survey.toml of the survey (format profileshift/1)",
        "threshold_mm": "keep shifts larger than this (mm)",
        "k_sigma": "... or larger than k_sigma standard errors",
        "exaggeration": "vector exaggeration (0 = automatic)",
    })
    params = [
        (QgsProcessingParameterFile("survey", "Survey file (survey.toml)",
                                    QgsProcessingParameterFile.File, "toml"), 120),
        (QgsProcessingParameterNumber("threshold_mm", "Threshold (mm)",
                                      QgsProcessingParameterNumber.Double, 10.0, False, 0.0), 200),
        (QgsProcessingParameterNumber("k_sigma", "Significance factor k (k sigma)",
                                      QgsProcessingParameterNumber.Double, 3.0, False, 0.0), 280),
        (QgsProcessingParameterNumber("exaggeration", "Vector exaggeration (0 = automatic)",
                                      QgsProcessingParameterNumber.Double, 0.0, False, 0.0), 360),
    ]
    for p, x in params:
        mp = QgsProcessingModelParameter(p.name())
        mp.setPosition(QPointF(x, 60))
        m.addModelParameter(p, mp)

    run = QgsProcessingModelChildAlgorithm("profileshift:runsurvey")
    run.setChildId("runsurvey")
    run.setDescription("Run a survey file")
    run.setPosition(QPointF(160, 180))
    run.addParameterSources("SURVEY", [Src.fromModelParameter("survey")])
    run.addParameterSources("METHOD", [Src.fromStaticValue(0)])
    run.addParameterSources("EXAGGERATION", [Src.fromModelParameter("exaggeration")])
    run.addParameterSources("CONFIDENCE", [Src.fromStaticValue(0.0)])
    out = QgsProcessingModelOutput("benchmarks", "Benchmark shifts")
    out.setChildOutputName("OUTPUT")
    out.setChildId("runsurvey")
    run.setModelOutputs({"benchmarks": out})
    m.addChildAlgorithm(run)

    vec = QgsProcessingModelChildAlgorithm("profileshift:displacementvectors")
    vec.setChildId("vectors")
    vec.setDescription("Displacement vectors from shifts")
    vec.setPosition(QPointF(160, 280))
    vec.addParameterSources("INPUT", [Src.fromChildOutput("runsurvey", "OUTPUT")])
    vec.addParameterSources("MODE", [Src.fromStaticValue(0)])
    vec.addParameterSources("EXAGGERATION", [Src.fromModelParameter("exaggeration")])
    vec.addParameterSources("CONFIDENCE", [Src.fromStaticValue(0.0)])
    for key, field in (("FIELD_DE", "dE_mm"), ("FIELD_DN", "dN_mm"), ("FIELD_COV_EE", "cov_EE_mm2"),
                       ("FIELD_COV_EN", "cov_EN_mm2"), ("FIELD_COV_NN", "cov_NN_mm2")):
        vec.addParameterSources(key, [Src.fromStaticValue(field)])
    out = QgsProcessingModelOutput("vectors", "Displacement vectors")
    out.setChildOutputName("VECTORS")
    out.setChildId("vectors")
    vec.setModelOutputs({"vectors": out})
    m.addChildAlgorithm(vec)

    sel = QgsProcessingModelChildAlgorithm("native:extractbyexpression")
    sel.setChildId("significant")
    sel.setDescription("Significant or large shifts")
    sel.setPosition(QPointF(160, 380))
    sel.addParameterSources("INPUT", [Src.fromChildOutput("vectors", "VECTORS")])
    sel.addParameterSources("EXPRESSION", [Src.fromExpression(EXPRESSION)])
    out = QgsProcessingModelOutput("significant", "Significant or large shifts")
    out.setChildOutputName("OUTPUT")
    out.setChildId("significant")
    sel.setModelOutputs({"significant": out})
    m.addChildAlgorithm(sel)
    return m


def build_velocities_model():
    """The model of profileshift_significant_velocities.model3."""
    from qgis.core import (
        QgsProcessingModelAlgorithm,
        QgsProcessingModelChildAlgorithm,
        QgsProcessingModelChildParameterSource as Src,
        QgsProcessingModelOutput,
        QgsProcessingModelParameter,
        QgsProcessingParameterFile,
        QgsProcessingParameterNumber,
    )
    from qgis.PyQt.QtCore import QPointF

    m = QgsProcessingModelAlgorithm("Significant benchmark velocities", "profileshift",
                                    "profileshift_significant_velocities")
    m.setHelpContent({
        "ALG_DESC": "Template: reduce a survey of many series (profileshift/2, or a "
                    "profileshift/1 file as two epochs) as profileshift epochs does, and "
                    "keep the benchmarks whose velocity is significant at the level alpha "
                    "(significant_v: the east, north or vertical velocity differs from 0 by "
                    "a Student t test). series and series_vectors are temporal layers.",
        "survey": "survey.toml of the survey (format profileshift/2)",
        "alpha": "significance level of the velocity test",
        "exaggeration": "vector exaggeration (0 = automatic)",
    })
    params = [
        (QgsProcessingParameterFile("survey", "Survey file (survey.toml, profileshift/2)",
                                    QgsProcessingParameterFile.File, "toml"), 120),
        (QgsProcessingParameterNumber("alpha", "Significance level alpha",
                                      QgsProcessingParameterNumber.Double, 0.05, False, 0.0,
                                      1.0), 260),
        (QgsProcessingParameterNumber("exaggeration", "Vector exaggeration (0 = automatic)",
                                      QgsProcessingParameterNumber.Double, 0.0, False, 0.0), 400),
    ]
    for p, x in params:
        mp = QgsProcessingModelParameter(p.name())
        mp.setPosition(QPointF(x, 60))
        m.addModelParameter(p, mp)

    run = QgsProcessingModelChildAlgorithm("profileshift:runepochs")
    run.setChildId("runepochs")
    run.setDescription("Run a many-series survey file")
    run.setPosition(QPointF(200, 190))
    run.addParameterSources("SURVEY", [Src.fromModelParameter("survey")])
    run.addParameterSources("METHOD", [Src.fromStaticValue(0)])
    run.addParameterSources("ALPHA", [Src.fromModelParameter("alpha")])
    run.addParameterSources("EXAGGERATION", [Src.fromModelParameter("exaggeration")])
    outputs = {}
    for name, child, label in (("series", "SERIES", "Cumulative shifts per epoch"),
                               ("series_vectors", "SERIES_VECTORS",
                                "Cumulative shift vectors per epoch"),
                               ("velocities", "VELOCITIES", "Velocities"),
                               ("history", "HISTORY", "History pictures")):
        out = QgsProcessingModelOutput(name, label)
        out.setChildOutputName(child)
        out.setChildId("runepochs")
        outputs[name] = out
    run.setModelOutputs(outputs)
    m.addChildAlgorithm(run)

    sel = QgsProcessingModelChildAlgorithm("native:extractbyexpression")
    sel.setChildId("significant")
    sel.setDescription("Benchmarks with a significant velocity")
    sel.setPosition(QPointF(200, 320))
    sel.addParameterSources("INPUT", [Src.fromChildOutput("runepochs", "VELOCITIES")])
    # a boolean field: true in a memory layer, 1 in a GeoPackage
    sel.addParameterSources("EXPRESSION", [Src.fromStaticValue('"significant_v"')])
    out = QgsProcessingModelOutput("significant_velocities",
                                   "Benchmarks with a significant velocity")
    out.setChildOutputName("OUTPUT")
    out.setChildId("significant")
    sel.setModelOutputs({"significant_velocities": out})
    m.addChildAlgorithm(sel)
    return m


MODELS = (("profileshift_significant_shifts.model3", build_model),
          ("profileshift_significant_velocities.model3", build_velocities_model))


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    folder = Path(argv[0]) if argv else DEFAULT_DIR
    app, plugin = qgis_session.start(ROOT)   # the child algorithms must resolve
    folder.mkdir(parents=True, exist_ok=True)
    status = 0
    for name, build in MODELS:
        model = build()
        target = folder / name
        if not model.toFile(str(target)):
            print("could not write %s" % target, file=sys.stderr)
            status = 1
        else:
            print(target)
        model = None
    qgis_session.stop(app, plugin)
    return status


if __name__ == "__main__":
    sys.exit(main())
