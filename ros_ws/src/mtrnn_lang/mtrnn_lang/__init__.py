"""mtrnn_lang: grounded verb-noun commands for a simulated iCub (Zhong et al.)."""
