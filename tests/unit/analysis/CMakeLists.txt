# Unit tests of analysis.
cr10_test(test_analysis SOURCES test_beta.cpp test_csv.cpp LIBS analysis)
