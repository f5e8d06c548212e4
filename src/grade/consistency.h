// A name checked against the student's other scenes, where one program drew them all (a shader
// submission): a mistake that explains one image must hold on every other scene the same code
// drew, or it is not what that code does. Not for: image submissions, whose scenes may each be
// made another way, or the diagnosis of one image (grade_stages.h).
#pragma once
#include <string>
#include <vector>

#include "grade/grade.h"

namespace phongref {

// For each scene of each student with a named mistake (Diagnosis::diagnosed), every other scene
// of that student whose image can be measured (graded, or barred by NaN alone and diagnosed) and
// was not itself named with those mistakes is tested against phongref's render of it with them:
// the image must pass the overall and outliers criteria against that render's full band
// (full_band, measure.h; one of its forms, mistake_forms) as a correct image passes them against
// the correct render's. Where one fails, the name is withdrawn (diagnosed false,
// Diagnosis::contradicted with that scene's figures) and the feedback rewritten. A scene whose
// fit names a number, or with infinite pixels (read as 0, they make up differences), is not
// used as evidence either way. folders[k]: student k's folder, as grade_class read it.
void check_names_across_scenes(const Assignment& a, const std::string& submissions, const std::vector<std::string>& folders,
                               std::vector<StudentGrade>& students, int threads);

}  // namespace phongref
